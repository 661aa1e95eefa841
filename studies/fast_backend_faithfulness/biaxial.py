"""The biaxial part of ``studies/fast_backend_faithfulness/plan.md`` (its fourth amendment): does
the biaxial fast backend (the coarse-mesh far field, probed near fields) move the biaxial rows,
paired run for run with the exact model.

``python -m studies.fast_backend_faithfulness.biaxial make --size biaxial_n48 --arm exact
--workdir DIR`` makes the size's missing blocks of one arm: each block one ``mcepm validate``
table of the block's samples, its runs reduced into the arm's run ledger
(``studies/fast_backend_faithfulness/<size>/<arm>/ledger``, committed as they come, so the
study resumes on another machine); ``read --size biaxial_n48`` prints the amendment's reading.

Reading (fixed in the plan): per row and block ``b``, ``D_b = fast - exact`` of the block's
estimates -- ``theta_sh_biaxial_phi65`` and ``theta_sh_biaxial_phi65_plastic_field`` (the final
band) from the block tables, ``peak_q`` the mean over the block's runs of the peak of
``q = (sigma_1 - sigma_3) / 2`` (``summary.sigma_peak`` of their ledger entries); ``D``, ``se``,
``t`` and the criterion ``|D| + t se <= limit`` as in :func:`studies.fast_backend_faithfulness.run
.paired_blocks`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from studies.fast_backend_faithfulness.run import (
    FOLDER,
    PLAN,
    Limits,
    block_study_main,
    make_blocks,
    paired_blocks,
    report,
)

#: The biaxial fast backend under test: ``--set`` values of every run of the ``fast`` arm.
BIAXIAL_FAST_SETTINGS = (
    "dynamics.response_backend=coarse_far_field",
    "dynamics.near_field_construction=probing",
    "dynamics.near_radius=12",
    "dynamics.probe_separation=32",
    "dynamics.coarse_factor=3",
    "dynamics.coarse_fit=1.25",
)
ARMS = ("exact", "fast")
#: The exact arm at N = 80 keeps at most this many MB of response columns (speed only: not part
#: of a run's parameters, so both arms' runs pair; two runs at once fit the 24 GB machine).
EXACT_CACHE_MEGABYTES = {"biaxial_n80": 7000}

RESOLUTION_LIMITS: Limits = {
    "theta_sh_biaxial_phi65": ("absolute", 0.75),
    "theta_sh_biaxial_phi65_plastic_field": ("absolute", 0.75),
    "peak_q": ("relative", 0.01),
}
TREND_LIMITS: Limits = {
    "theta_sh_biaxial_phi65": ("absolute", 1.5),
    "theta_sh_biaxial_phi65_plastic_field": ("absolute", 1.5),
    "peak_q": None,
}
#: The rows read from the block tables (the others from the ledger entries).
TABLE_ROWS = ("theta_sh_biaxial_phi65", "theta_sh_biaxial_phi65_plastic_field")

#: ``size -> (N across W, blocks, samples per block, first seed, limits, least blocks read)``;
#: block ``b`` runs seeds ``first + samples b ... first + samples (b + 1) - 1``.
SIZES: dict[str, tuple[int, int, int, int, Limits, int]] = {
    "biaxial_n48": (48, 16, 4, 41000, RESOLUTION_LIMITS, 14),
    "biaxial_n80": (80, 8, 2, 42000, TREND_LIMITS, 7),
}


def arm_settings(size: str, arm: str) -> tuple[str, ...]:
    """The ``--set`` values of ``arm`` at ``size``."""
    if size not in SIZES:
        raise ValueError(f"size must be one of {sorted(SIZES)}, got {size!r}")
    if arm == "fast":
        return BIAXIAL_FAST_SETTINGS
    if arm == "exact":
        megabytes = EXACT_CACHE_MEGABYTES.get(size)
        return () if megabytes is None else (f"dynamics.cache_megabytes={megabytes}",)
    raise ValueError(f"arm must be one of {ARMS}, got {arm!r}")


def block_seeds(size: str, block: int) -> range:
    """The seeds of ``block`` at ``size``."""
    _, blocks, samples, first, _, _ = SIZES[size]
    if not 0 <= block < blocks:
        raise ValueError(f"block must be in [0, {blocks - 1}] at {size}, got {block}")
    return range(first + samples * block, first + samples * (block + 1))


def block_path(size: str, arm: str, block: int) -> Path:
    """The table of ``block`` of ``arm`` at ``size``."""
    return FOLDER / size / arm / f"block{block:02d}.json"


def ledger_path(size: str, arm: str) -> Path:
    """The run ledger of ``arm`` at ``size`` (every block's runs)."""
    return FOLDER / size / arm / "ledger"


def block_command(size: str, arm: str, block: int, workdir: Path, workers: int) -> list[str]:
    """The ``mcepm validate`` command of one block (the plan quotes it)."""
    n, _, samples, _, _, _ = SIZES[size]
    command = [
        sys.executable,
        "-m",
        "mcepm.cli",
        "validate",
        "--preset",
        "quick",
        "--only",
        "theta_sh_biaxial_phi65",
        "--biaxial-n",
        str(n),
        "--samples",
        str(samples),
        "--seed",
        str(block_seeds(size, block)[0]),
        "--workers",
        str(workers),
        "--workdir",
        str(workdir / size / arm),
        "--ledger",
        str(ledger_path(size, arm)),
        "--json",
        str(block_path(size, arm, block)),
    ]
    for setting in arm_settings(size, arm):
        command += ["--set", setting]
    return command


def make(size: str, arm: str, workdir: Path, workers: int) -> list[int]:
    """Run the missing blocks of ``arm`` at ``size`` in order
    (:func:`studies.fast_backend_faithfulness.run.make_blocks`)."""
    _, blocks, _, _, _, _ = SIZES[size]
    return make_blocks(
        (
            (block, block_path(size, arm, block), block_command(size, arm, block, workdir, workers))
            for block in range(blocks)
        ),
        f"{arm} at {size}",
    )


def peak_q_by_seed(folder: Path) -> dict[int, float]:
    """``seed -> peak q`` (``summary.sigma_peak``) of every entry of the run ledger ``folder``;
    ValueError if two entries share a seed (one arm, one backend: a seed is one run)."""
    from mcepm.validation.suite.ledger import RunLedger

    peaks: dict[int, float] = {}
    for entry in RunLedger(folder).entries():
        seed = int(entry.parameters["seed"])
        if seed in peaks:
            raise ValueError(f"{folder}: two entries of seed {seed}")
        peaks[seed] = float(entry.summary.sigma_peak)
    return peaks


def block_estimates(size: str, arm: str, block: int, peaks: dict[int, float]) -> dict[str, Any]:
    """``row -> estimate`` of one block: the table rows of :data:`TABLE_ROWS` (None where the
    table has no estimate) and ``peak_q``, the mean of the block's runs' peaks (every run must
    have its ledger entry)."""
    rows = {
        row["name"]: row["measured"]
        for row in json.loads(block_path(size, arm, block).read_text())["rows"]
    }
    estimates: dict[str, Any] = {name: rows.get(name) for name in TABLE_ROWS}
    seeds = block_seeds(size, block)
    missing = [seed for seed in seeds if seed not in peaks]
    if missing:
        raise ValueError(f"{ledger_path(size, arm)}: no entry of seeds {missing}")
    estimates["peak_q"] = sum(peaks[seed] for seed in seeds) / len(seeds)
    return estimates


def read(size: str) -> dict[str, Any]:
    """The amendment's reading of ``size``: every block table of both arms must exist (the plan
    reads no partial study)."""
    if size not in SIZES:
        raise ValueError(f"size must be one of {sorted(SIZES)}, got {size!r}")
    _, blocks, _, _, limits, least = SIZES[size]
    missing = [
        str(block_path(size, arm, b))
        for arm in ARMS
        for b in range(blocks)
        if not block_path(size, arm, b).exists()
    ]
    if missing:
        raise ValueError(f"{len(missing)} block tables missing, e.g. {missing[0]}")
    tables = {}
    runtime = {}
    for arm in ARMS:
        peaks = peak_q_by_seed(ledger_path(size, arm))
        tables[arm] = [block_estimates(size, arm, b, peaks) for b in range(blocks)]
        runtime[arm] = sum(
            json.loads(block_path(size, arm, b).read_text()).get("runtime_s") or 0.0
            for b in range(blocks)
        )
    rows = paired_blocks(tables["exact"], tables["fast"], limits, least)
    verdicts = [row["faithful"] for row in rows if limits[row["row"]] is not None]
    return {
        "study": PLAN,
        "size": size,
        "fast_settings": list(BIAXIAL_FAST_SETTINGS),
        "rows": rows,
        "table_runtime_s": runtime,
        "faithful": None if None in verdicts else all(verdicts),
    }


def main(argv=None) -> int:
    """The amendment's command line (module docstring)."""
    return block_study_main(
        argv,
        description=__doc__.splitlines()[0],
        reads={"read": read},
        sizes=SIZES,
        arms=ARMS,
        make_arm=make,
        report=report,
    )


if __name__ == "__main__":
    raise SystemExit(main())
