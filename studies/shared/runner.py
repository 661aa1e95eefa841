"""What the studies' scripts share: where the committed studies are, the real runs a study reads
(the row's case in a run ledger, one run's mesh and window rebuilt and checked, the run files
checked against their ledger entries), the match of a synthetic width curve to a real width, the
mean-with-interval statistic, and one command-line runner (:func:`study_command`: run-folder
options, ``--json``, errors as one ``parser.error`` line, provenance, the atomic result file).
Angles in degrees.

The studies are not part of the installed package: run them from the checkout's root as
``python -m studies.<name>.run ...`` (``studies/README.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mcepm.validation.observables.extrapolation import Z90
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.observables.window import MeasurementWindow

#: The committed studies (``studies/`` of the checkout).
STUDY = Path(__file__).resolve().parents[1]
#: The row's case (``theta_sh_biaxial_phi65`` at the suite's pressure): the ledger's other runs
#: (phi = 30, the envelope's pressures) are not its runs.
ROW = "theta_sh_biaxial_phi65"
CASE = {"phi_deg": 65.0, "dilatancy": 0.0, "pressure": 8.0}
#: The two sets of real biaxial runs (exact model) that the run-file studies read: the primary
#: set (``activity_turning/ledger``, N = 48, seeds 324-339) carries their criteria, the secondary
#: one (``biaxial_theta_sh/ledger_n80_exact``, N = 80, seeds 300-307) is reported without one.
PRIMARY_SEEDS = tuple(range(324, 340))
SECONDARY_SEEDS = tuple(range(300, 308))
PRIMARY_LEDGER = STUDY / "activity_turning" / "ledger"
SECONDARY_LEDGER = STUDY / "biaxial_theta_sh" / "ledger_n80_exact"


def interpolate_match(widths: Sequence[float], sigmas: Sequence[float], biases, target: float):
    """``(w*, b*, inside)`` from the grid ``widths (k,)`` (increasing), the synthetic mean peak
    widths ``sigmas (k,)`` and biases ``biases (k,)``: the width at which ``sigmas(w)`` equals
    ``target``, and the bias there, linear in ``w`` between grid points. The curve need not be
    monotone (wide bands' fits saturate): the *first* bracketing pair from the narrow end is used.
    Outside the range of the grid's values the end whose value is nearer (``inside`` False)."""
    w = np.asarray(widths, dtype=float)
    s = np.asarray(sigmas, dtype=float)
    b = np.asarray(biases, dtype=float)
    if not (w.shape == s.shape == b.shape and w.size >= 2 and np.all(np.diff(w) > 0)):
        raise ValueError(
            "widths must increase and match sigmas and biases in length (>= 2 grid points), got "
            f"{w.size}, {s.size}, {b.size}"
        )
    for k in range(w.size - 1):
        lo, hi = sorted((s[k], s[k + 1]))
        if lo <= target <= hi and s[k + 1] != s[k]:
            t = (target - s[k]) / (s[k + 1] - s[k])
            return float(w[k] + t * (w[k + 1] - w[k])), float(b[k] + t * (b[k + 1] - b[k])), True
    end = 0 if abs(target - s[0]) <= abs(target - s[-1]) else -1
    return float(w[end]), float(b[end]), False


def match_cells(cells: Sequence[dict], sigma_key: str, bias_key: str, target: float) -> dict:
    """:func:`interpolate_match` over the grid ``cells`` (dicts with ``width_h``, increasing)
    whose ``sigma_key`` and ``bias_key`` are both set: ``{"width_h", "bias_deg",
    "inside_grid"}``. FitFailedError with fewer than 2 such cells."""
    from mcepm.validation.errors import FitFailedError

    usable = [c for c in cells if c[sigma_key] is not None and c[bias_key] is not None]
    if len(usable) < 2:
        raise FitFailedError(f"fewer than 2 grid widths with {sigma_key} and {bias_key}")
    w, b, inside = interpolate_match(
        [c["width_h"] for c in usable],
        [c[sigma_key] for c in usable],
        [c[bias_key] for c in usable],
        target,
    )
    return {"width_h": w, "bias_deg": b, "inside_grid": inside}


def entry_backend(entry) -> str:
    """The response backend of a ledger entry's run (``"exact"`` unless its parameters say)."""
    from mcepm.validation.suite.ledger import run_backend

    return run_backend(entry.parameters)


def row_entries(ledger: Path, settings: AnalysisSettings, backend: str | None) -> list:
    """The ledger's entries of the row's case (:data:`CASE`), of ``backend`` when given; a
    ledger whose runs of the case have several backends needs ``backend``."""
    from mcepm.validation.suite.ledger import RunLedger

    # Any: LedgerEntry borrows RunAnalysis's properties (case, beta_deg), which mypy does not
    # bind to it
    found: list[Any] = RunLedger(ledger, settings).entries()
    entries = [e for e in found if all(float(e.case[k]) == v for k, v in CASE.items())]
    backends = sorted({entry_backend(e) for e in entries})
    if backend is None and len(backends) > 1:
        raise ValueError(f"ledger {ledger}: runs of backends {backends}; name one with --backend")
    entries = [e for e in entries if backend is None or entry_backend(e) == backend]
    if not entries:
        raise ValueError(
            f"ledger {ledger}: no entry for these analysis settings and the case {CASE}"
            + ("" if backend is None else f" and backend {backend!r}")
        )
    return entries


def entry_window(
    entry, settings: AnalysisSettings
) -> tuple[MeasurementWindow, np.ndarray, np.ndarray]:
    """``(window, centroids (n_el, 2), areas (n_el,))`` of a biaxial ledger entry's run: its mesh
    rebuilt from its parameters (:func:`mcepm.sim.model.build_mesh`) and the window of
    :func:`~mcepm.validation.observables.biaxial_analysis.sample_window`; ValueError unless the
    window equals the one the entry was measured in."""
    from mcepm.sim.model import build_mesh
    from mcepm.sim.parameters import RunParameters
    from mcepm.validation.observables.biaxial_analysis import sample_window

    parameters = RunParameters.from_dict(entry.parameters)
    mesh = build_mesh(parameters)
    centroids, areas = mesh.centroids(), mesh.areas()
    window = sample_window(centroids, (mesh.lx, mesh.ly), parameters.mesh.n, settings)
    if not (
        np.allclose(window.size, entry.geometry.box, rtol=1e-12)
        and np.isclose(window.h, entry.geometry.h, rtol=1e-12)
    ):
        raise ValueError(
            f"the rebuilt window {window.size}, h {window.h} is not the runs' "
            f"{entry.geometry.box}, h {entry.geometry.h}"
        )
    return window, centroids, areas


def real_run_files(entries: Sequence, runs: Path) -> list[Path]:
    """The run file of each entry (``runs / (entry.run + ".h5")``), checked before anything is
    computed: ValueError naming a missing file, an incomplete run or one whose parameters are not
    the entry's."""
    import json

    import h5py

    paths = []
    for entry in entries:
        path = runs / f"{entry.run}.h5"
        if not path.is_file():
            raise ValueError(f"--runs: no run file {path} for the ledger's run {entry.run}")
        try:
            with h5py.File(path, "r") as handle:
                stored = handle.attrs["parameters"]
                status = handle.attrs.get("status")
        except (OSError, KeyError) as error:
            raise ValueError(f"--runs: {path} is not a run file ({error})") from None
        if status != "complete":
            raise ValueError(f"--runs: {path} is not a complete run (status {status!r})")
        if json.loads(stored) != entry.parameters:
            raise ValueError(f"--runs: {path} holds other parameters than the ledger's {entry.run}")
        paths.append(path)
    return paths


def shown_path(path: Path) -> str:
    """``path`` relative to the checkout (the folder above ``studies/``) when inside it."""
    try:
        return str(path.resolve().relative_to(STUDY.parent))
    except ValueError:
        return str(path)


def add_ledger_options(parser, mesh_seed: int) -> None:
    """The options of the synthetic-band studies, matched to the real runs of one ledger:
    ``--ledger`` (default :data:`SECONDARY_LEDGER`), ``--backend``, ``--mesh-seed`` (default
    ``mesh_seed``); each study adds its own inputs."""
    parser.add_argument("--ledger", type=Path, default=SECONDARY_LEDGER)
    parser.add_argument(
        "--backend", default=None, help="only the ledger's runs of this response backend"
    )
    parser.add_argument("--mesh-seed", type=int, default=mesh_seed, help="seed of the mesh's run")


def mean_interval(values: Sequence[float], *, z: float = Z90) -> dict[str, Any]:
    """``{"n", "mean", "se", "low", "high"}`` of ``values``: the mean, ``se`` = sample standard
    deviation (ddof 1) / sqrt(n) and the interval ``mean +- z se`` (None below 2 values). The one
    definition of the studies' mean-and-interval statistic (paired differences included)."""
    data = np.asarray(values, dtype=float)
    if data.size < 2:
        return {"n": int(data.size), "mean": None, "se": None, "low": None, "high": None}
    mean = float(data.mean())
    se = float(data.std(ddof=1) / math.sqrt(data.size))
    return {
        "n": int(data.size),
        "mean": mean,
        "se": se,
        "low": mean - z * se,
        "high": mean + z * se,
    }


def write_result(result: dict, path: Path | None) -> None:
    """Write ``result`` as indented JSON to ``path`` (nothing when None), atomically."""
    from mcepm.common import write_json

    if path is not None:
        write_json(path, result)


def add_run_folder_arguments(parser, ledger: Path, secondary_ledger: Path) -> None:
    """The run-file readers' folder options on ``parser``: ``--runs`` (required),
    ``--secondary-runs``, ``--ledger`` and ``--secondary-ledger`` (defaults as given)."""
    parser.add_argument("--runs", type=Path, required=True, help="the primary runs' files")
    parser.add_argument("--secondary-runs", type=Path, default=None)
    parser.add_argument("--ledger", type=Path, default=ledger)
    parser.add_argument("--secondary-ledger", type=Path, default=secondary_ledger)


def check_run_folders(parser, arguments) -> None:
    """``parser.error`` naming the option whose folder (of :func:`add_run_folder_arguments`;
    the secondary pair only when ``--secondary-runs`` is given) is not a folder."""
    folders = [("--runs", arguments.runs), ("--ledger", arguments.ledger)]
    if arguments.secondary_runs is not None:
        folders += [
            ("--secondary-runs", arguments.secondary_runs),
            ("--secondary-ledger", arguments.secondary_ledger),
        ]
    for flag, folder in folders:
        if not folder.is_dir():
            parser.error(f"{flag}: {folder} is not a folder")


def shown_value(value: float | None, form: str = "7.2f") -> str:
    """``value`` formatted by ``form`` for a printed table, ``"      -"`` when None."""
    return "      -" if value is None else format(value, form)


def shown_interval(value: dict[str, Any]) -> str:
    """A :func:`studies.shared.activity_pairs.paired_difference` result as printed:
    ``D +- se [low, high] (n runs, k left out)``, or ``not done (n runs)``."""
    if value["D"] is None:
        return f"not done ({value['n']} runs)"
    return (
        f"{value['D']:+.3f} +- {value['se']:.3f} [{value['low']:+.3f}, {value['high']:+.3f}] "
        f"({value['n']} runs, {value['n_left_out']} left out)"
    )


def case_entries(ledger: Path, settings: AnalysisSettings, seeds: Sequence[int]) -> list:
    """The exact-model entries of the row's case in ``ledger``, ordered by seed; ValueError
    unless their seeds are ``seeds``."""
    entries = sorted(
        row_entries(ledger, settings, "exact"), key=lambda e: int(e.parameters["seed"])
    )
    found = [int(e.parameters["seed"]) for e in entries]
    if found != list(seeds):
        raise ValueError(
            f"ledger {ledger}: the case's exact runs have seeds {found}, the plan's are "
            f"{seeds[0]}-{seeds[-1]}"
        )
    return entries


#: A run's recomputed angle must reproduce the committed one to this (degrees): the ledger's "to
#: rounding" (its map and profile paths differ by up to 1.3e-9 deg on these runs;
#: ``studies/activity_scale/plan.md``, amendment).
REPRODUCE_DEG = 1e-7


def check_reproduced(name: str, angle: float | None, references: Sequence[float | None]) -> None:
    """ValueError naming ``name`` unless ``angle`` equals every reference within
    :data:`REPRODUCE_DEG` (None only where the reference is None too)."""
    for reference in references:
        if (angle is None) != (reference is None) or (
            angle is not None and reference is not None and abs(angle - reference) > REPRODUCE_DEG
        ):
            raise ValueError(
                f"{name}: whole-annulus late angle {angle} is not the committed {reference}"
            )


def run_sets(
    runs: Path, secondary_runs: Path | None, ledger: Path, secondary_ledger: Path
) -> list[tuple[str, Path, tuple[int, ...], Path]]:
    """``[(name, ledger, seeds, run folder)]`` of the real run sets a run-file study reads: the
    primary set (:data:`PRIMARY_SEEDS`, which carries the criterion) and, when
    ``secondary_runs`` is given, the secondary one (:data:`SECONDARY_SEEDS`, reported)."""
    sets = [("primary", ledger, PRIMARY_SEEDS, runs)]
    if secondary_runs is not None:
        sets.append(("secondary", secondary_ledger, SECONDARY_SEEDS, secondary_runs))
    return sets


def set_block(ledger: Path, runs: Path, summary: dict[str, Any], records: list) -> dict[str, Any]:
    """One run set's block of a study's result: where its ledger and run files are (relative to
    the checkout), its ``summary`` and its per-run ``records``."""
    return {"ledger": shown_path(ledger), "run_files": shown_path(runs), **summary, "runs": records}


def run_folder_options(arguments) -> dict[str, Any]:
    """The keyword arguments of a run-file study's ``run_study`` from the options of
    :func:`add_run_folder_arguments` (``--runs`` is its first, positional, argument)."""
    return {
        "secondary_runs": arguments.secondary_runs,
        "ledger": arguments.ledger,
        "secondary_ledger": arguments.secondary_ledger,
    }


def print_sets(blocks: dict[str, Any], print_set: Callable[[str, dict[str, Any]], None]) -> None:
    """``print_set`` of the primary block of ``blocks`` and, where there is one, of the secondary
    block, which the plans report without a criterion."""
    print_set("primary", blocks["primary"])
    if "secondary" in blocks:
        print_set("secondary (no criterion)", blocks["secondary"])


def study_prog() -> str | None:
    """The program name a study's parser shows: ``python -m studies.<name>.run`` when the running
    script is a study's ``run.py`` (argparse would say ``run.py`` of every study), else None
    (argparse's own, e.g. under pytest)."""
    import sys

    script = Path(sys.argv[0]) if sys.argv and sys.argv[0] else None
    if script is None or script.name != "run.py" or script.parent.parent.name != "studies":
        return None
    return f"python -m studies.{script.parent.name}.run"


def study_command(
    argv: Sequence[str] | None,
    *,
    description: str,
    run: Callable[[Any], dict[str, Any]],
    report: Callable[[dict[str, Any], Any], None],
    add_options: Callable[[Any], None] | None = None,
    run_folders: tuple[Path, Path] | None = None,
    provenance_parameters: Callable[[dict[str, Any], Any], dict[str, Any]] | None = None,
    seed: int | None = None,
) -> int:
    """The command line of a study script, one definition for all of them.

    Parameters
    ----------
    argv : sequence of str or None
        The arguments (None: ``sys.argv[1:]``).
    description : str
        The parser's description.
    run : callable
        ``run(arguments) -> result``: everything the plan computes, JSON-ready, with a ``"study"``
        key; a ValueError it raises becomes one ``parser.error`` line (exit status 2).
    report : callable
        ``report(result, arguments)``: prints the result.
    add_options : callable, optional
        ``add_options(parser)``: the study's own options (``--json`` is added here).
    run_folders : (Path, Path), optional
        Default primary and secondary ledgers: adds ``--runs``, ``--secondary-runs``,
        ``--ledger``, ``--secondary-ledger`` (:func:`add_run_folder_arguments`), checked before
        any work (:func:`check_run_folders`).
    provenance_parameters : callable, optional
        ``(result, arguments) -> dict`` of the parameters recorded in the result's provenance
        (default ``{"study": result["study"]}``).
    seed : int, optional
        The seed recorded in the provenance (a study that draws random numbers of its own).

    Returns
    -------
    int
        0; the result is written atomically to ``--json`` when given.
    """
    import argparse

    from mcepm.common import provenance

    parser = argparse.ArgumentParser(prog=study_prog(), description=description)
    if run_folders is not None:
        add_run_folder_arguments(parser, *run_folders)
    if add_options is not None:
        add_options(parser)
    parser.add_argument("--json", type=Path, default=None, help="write the result here")
    arguments = parser.parse_args(argv)
    if run_folders is not None:
        check_run_folders(parser, arguments)
    try:
        result = run(arguments)
    except ValueError as error:
        parser.error(str(error))
    parameters = (
        {"study": result["study"]}
        if provenance_parameters is None
        else provenance_parameters(result, arguments)
    )
    result["provenance"] = provenance(parameters, seed=seed)
    report(result, arguments)
    write_result(result, arguments.json)
    return 0


__all__ = [
    "CASE",
    "PRIMARY_LEDGER",
    "PRIMARY_SEEDS",
    "REPRODUCE_DEG",
    "ROW",
    "SECONDARY_LEDGER",
    "SECONDARY_SEEDS",
    "STUDY",
    "add_ledger_options",
    "add_run_folder_arguments",
    "case_entries",
    "check_reproduced",
    "check_run_folders",
    "entry_backend",
    "entry_window",
    "interpolate_match",
    "match_cells",
    "mean_interval",
    "print_sets",
    "real_run_files",
    "row_entries",
    "run_folder_options",
    "run_sets",
    "set_block",
    "shown_interval",
    "shown_path",
    "shown_value",
    "study_command",
    "study_prog",
    "write_result",
]
