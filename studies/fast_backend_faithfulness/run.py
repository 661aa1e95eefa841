"""The study ``studies/fast_backend_faithfulness/plan.md``: does the fast backend (probed near
fields, continuum far field) move the periodic suite rows, paired run for run with the exact model.

``python -m studies.fast_backend_faithfulness.run make --size n48 --arm exact --workdir DIR``
makes the size's missing blocks of one arm (each block one ``mcepm validate`` table of four paired
runs per row family, written atomically to ``studies/fast_backend_faithfulness/<size>/<arm>/``;
a block whose table exists is not run again, so the study resumes where it stopped);
``python -m studies.fast_backend_faithfulness.run read --size n48`` prints the plan's reading;
``make --size n80 --arm fast_flush4`` (a knob arm, :data:`KNOB_ARMS`) and ``read-knobs --size n80``
those of the amendment on the n80 shift; ``make --size n80_fresh --arm <exact, fast or
fast_fe_far_field>`` and ``read-fresh --size n80_fresh`` those of the second amendment (the
replicate on fresh seeds and the finite-element far field).

Reading (fixed in the plan): per row and block ``b``, ``D_b = fast - exact`` of the two tables'
estimates; ``D`` their mean, ``se`` their standard deviation / sqrt(B) over the ``B`` blocks with
both estimates, and the row is **faithful** when ``|D| + t se <= limit`` with ``t`` the one-sided
95 % Student quantile of ``B - 1`` degrees of freedom.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any

from studies.shared.runner import STUDY as STUDIES

PLAN = "studies/fast_backend_faithfulness/plan.md"
FOLDER = STUDIES / "fast_backend_faithfulness"

#: The fast backend under test: ``--set`` values of every run of the ``fast`` arm.
FAST_SETTINGS = (
    "dynamics.response_backend=continuum_far_field",
    "dynamics.near_field_construction=probing",
    "dynamics.near_radius=12",
    "dynamics.probe_separation=32",
)

Limits = dict[str, tuple[str, float] | None]

#: ``row -> (kind, limit)`` of the criterion: ``("absolute", deg)`` or ``("relative", fraction
#: of the exact estimate)``; ``None``: reported, no criterion.
RESOLUTION_LIMITS: Limits = {
    "theta_max_phi65": ("absolute", 0.75),
    "theta_sh_phi65": ("absolute", 0.75),
    "sigma_y_p8": ("relative", 0.01),
    "peak_strain_p8": ("relative", 0.01),
}
TREND_LIMITS: Limits = {
    "theta_max_phi65": ("absolute", 1.5),
    "theta_sh_phi65": ("absolute", 1.5),
    "sigma_y_p8": None,
    "peak_strain_p8": None,
}

#: ``size -> (mesh n, blocks, first seed, limits, smallest number of blocks read)``; block ``b``
#: runs seeds ``first + 4 b ... first + 4 b + 3``, one at each loading angle of :data:`BETAS`.
SIZES: dict[str, tuple[int, int, int, Limits, int]] = {
    "n48": (48, 16, 20000, RESOLUTION_LIMITS, 14),
    "n80": (80, 8, 21000, TREND_LIMITS, 7),
    # the second amendment: the n80 comparison replicated on fresh seeds, with the far-field arm
    "n80_fresh": (80, 16, 31000, TREND_LIMITS, 14),
}
BETAS = "0,15,30,45"
ROW_FAMILIES = "theta_max_phi65,theta_sh_phi65,stress_strain"
ARMS = ("exact", "fast")

#: The knob arms of the amendment on the n80 shift (plan, "Amendment"): the fast backend with one
#: setting changed, each run on the n80 blocks' seeds and read against the same exact tables.
#: ``fast_separation48``: classes of one element at n = 80 (no shared probing solve: the
#: on-demand near fields); ``fast_radius16``: the hand-over from 8-16 h instead of 6-12 h (the
#: smallest separation the probing allows there, 2 R + 8 = 40); ``fast_flush4``: the far field
#: at most 3 sub-steps late instead of 15.
#: ``fast_fe_far_field`` (the second amendment): the far field beyond R from the finite-element
#: solves (the ``near_field`` backend: unweighted probed near fields, exact flushes) instead of
#: the continuum kernel, everything else as ``fast``. ``fast_resolve50`` (the third amendment):
#: the exact re-solves, which restore the finite-element field, every 50 sub-steps instead of 500.
KNOB_ARMS: dict[str, tuple[str, ...]] = {
    "fast_separation48": ("dynamics.probe_separation=48",),
    "fast_radius16": ("dynamics.near_radius=16", "dynamics.probe_separation=40"),
    "fast_flush4": ("dynamics.far_field_interval=4",),
    "fast_fe_far_field": ("dynamics.response_backend=near_field",),
    "fast_resolve50": ("dynamics.resolve_interval=50",),
}
#: ``knob arm -> sizes`` at which it runs.
KNOB_SIZES: dict[str, tuple[str, ...]] = {
    "fast_separation48": ("n80",),
    "fast_radius16": ("n80",),
    "fast_flush4": ("n80",),
    "fast_fe_far_field": ("n80_fresh",),
    "fast_resolve50": ("n80_fresh", "n48"),
}
#: The knob arms the first amendment reads (``read-knobs``).
FIRST_KNOBS = ("fast_separation48", "fast_radius16", "fast_flush4")


def arm_settings(arm: str) -> tuple[str, ...]:
    """The ``--set`` values of ``arm``: none for ``exact``, :data:`FAST_SETTINGS` for ``fast``,
    and for a knob arm the fast settings with its own replacing those of the same name."""
    if arm == "exact":
        return ()
    if arm == "fast":
        return FAST_SETTINGS
    if arm not in KNOB_ARMS:
        raise ValueError(f"arm must be one of {ARMS + tuple(KNOB_ARMS)}, got {arm!r}")
    changed = {setting.split("=")[0]: setting for setting in KNOB_ARMS[arm]}
    kept = tuple(s for s in FAST_SETTINGS if s.split("=")[0] not in changed)
    return kept + tuple(changed.values())


def block_path(size: str, arm: str, block: int) -> Path:
    """The table of ``block`` of ``arm`` at ``size``."""
    return FOLDER / size / arm / f"block{block:02d}.json"


def block_command(size: str, arm: str, block: int, workdir: Path, workers: int) -> list[str]:
    """The ``mcepm validate`` command of one block (the plan quotes it)."""
    n, _, first, _, _ = SIZES[size]
    command = [
        sys.executable,
        "-m",
        "mcepm.cli",
        "validate",
        "--preset",
        "quick",
        "--n",
        str(n),
        "--only",
        ROW_FAMILIES,
        "--samples",
        "1",
        "--betas",
        BETAS,
        "--seed",
        str(first + 4 * block),
        "--workers",
        str(workers),
        "--workdir",
        str(workdir / size / arm),
        "--json",
        str(block_path(size, arm, block)),
    ]
    if arm in KNOB_ARMS and size not in KNOB_SIZES[arm]:
        raise ValueError(f"the knob arm {arm} runs at {KNOB_SIZES[arm]} only, got size {size!r}")
    for setting in arm_settings(arm):
        command += ["--set", setting]
    return command


def make_blocks(blocks, what: str) -> list[int]:
    """Run, in order, the ``(block, table path, command)`` of ``blocks`` whose table does not
    exist yet; returns the blocks run. A table is written only when its command has made every
    run (``mcepm validate`` exits 0 or 1, 1 meaning a row outside its tolerance, which is data
    here); any other exit stops with RuntimeError naming the block and ``what``."""
    made = []
    for block, path, command in blocks:
        if path.exists():
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        completed = subprocess.run(command)
        if completed.returncode not in (0, 1) or not path.exists():
            raise RuntimeError(f"block {block} of {what} failed (exit {completed.returncode})")
        made.append(block)
    return made


def make(size: str, arm: str, workdir: Path, workers: int) -> list[int]:
    """Run the missing blocks of ``arm`` at ``size`` in order (:func:`make_blocks`)."""
    _, blocks, _, _, _ = SIZES[size]
    return make_blocks(
        (
            (block, block_path(size, arm, block), block_command(size, arm, block, workdir, workers))
            for block in range(blocks)
        ),
        f"{arm} at {size}",
    )


def _estimates(path: Path) -> dict[str, float | None]:
    import json

    rows = json.loads(path.read_text())["rows"]
    return {row["name"]: row["measured"] for row in rows}


def student_quantile_95(dof: int) -> float:
    """One-sided 95 % quantile of Student's t with ``dof`` degrees of freedom."""
    from scipy.stats import t

    return float(t.ppf(0.95, dof))


def paired_blocks(
    exact: list[dict[str, float | None]],
    fast: list[dict[str, float | None]],
    limits: Limits,
    least_blocks: int,
) -> list[dict[str, Any]]:
    """The plan's reading of paired block tables (``exact[b]``, ``fast[b]``: row -> estimate):
    per row ``{"row", "blocks", "exact", "D", "se", "t", "low", "high", "limit",
    "faithful", "indistinguishable"}``; ``faithful`` None when the row has no criterion or fewer
    than ``least_blocks`` blocks with both estimates."""
    if len(exact) != len(fast):
        raise ValueError(f"{len(exact)} exact blocks against {len(fast)} fast blocks")
    out = []
    for name, criterion in limits.items():
        pairs: list[tuple[float, float]] = []
        for e, f in zip(exact, fast, strict=True):
            reference_value, candidate_value = e.get(name), f.get(name)
            if reference_value is not None and candidate_value is not None:
                pairs.append((float(reference_value), float(candidate_value)))
        count = len(pairs)
        row: dict[str, Any] = {"row": name, "blocks": count}
        if count < 2:
            row.update(exact=None, D=None, se=None, t=None, low=None, high=None, limit=None)
            row.update(faithful=None, indistinguishable=None)
            out.append(row)
            continue
        differences = [f - e for e, f in pairs]
        mean = sum(differences) / count
        sd = math.sqrt(sum((d - mean) ** 2 for d in differences) / (count - 1))
        se = sd / math.sqrt(count)
        t = student_quantile_95(count - 1)
        reference = sum(e for e, _ in pairs) / count
        limit: float | None = None
        if criterion is not None:
            kind, value = criterion
            limit = value if kind == "absolute" else value * abs(reference)
        row.update(
            exact=reference,
            D=mean,
            se=se,
            t=t,
            low=mean - t * se,
            high=mean + t * se,
            limit=limit,
            indistinguishable=bool(mean - t * se <= 0.0 <= mean + t * se),
            faithful=(
                None if limit is None or count < least_blocks else bool(abs(mean) + t * se <= limit)
            ),
        )
        out.append(row)
    return out


def _block_tables(size: str, arms) -> dict[str, list[dict[str, float | None]]]:
    """``arm -> [row -> estimate of block b]`` of every block of ``arms`` at ``size``;
    ValueError if any table is missing (the plan reads no partial study)."""
    blocks = SIZES[size][1]
    missing = [
        str(block_path(size, arm, b))
        for arm in arms
        for b in range(blocks)
        if not block_path(size, arm, b).exists()
    ]
    if missing:
        raise ValueError(f"{len(missing)} block tables missing, e.g. {missing[0]}")
    return {arm: [_estimates(block_path(size, arm, b)) for b in range(blocks)] for arm in arms}


def read(size: str) -> dict[str, Any]:
    """The reading of ``size`` from the committed block tables (all blocks of both arms must
    exist: the plan reads no partial study)."""
    _, _, _, limits, least = SIZES[size]
    tables = _block_tables(size, ARMS)
    rows = paired_blocks(tables["exact"], tables["fast"], limits, least)
    verdicts = [row["faithful"] for row in rows if limits[row["row"]] is not None]
    return {
        "study": PLAN,
        "size": size,
        "fast_settings": list(FAST_SETTINGS),
        "rows": rows,
        "faithful": None if None in verdicts else all(verdicts),
    }


def read_knobs(size: str = "n80") -> dict[str, Any]:
    """The amendment's reading (plan, "Amendment"): for every knob arm, its rows against the exact
    tables (``knob - exact``, the plan's paired statistic and the trend limit) and the change it
    makes to the fast backend's shift (``knob - fast``, the same statistic, no limit). All blocks
    of every arm must exist."""
    _, _, _, limits, least = SIZES[size]
    tables = _block_tables(size, ARMS + FIRST_KNOBS)
    angles = {name: limits[name] for name in ANGLE_ROWS}
    knobs = {}
    for arm in FIRST_KNOBS:
        against_exact = paired_blocks(tables["exact"], tables[arm], angles, least)
        against_fast = paired_blocks(tables["fast"], tables[arm], dict.fromkeys(angles), least)
        knobs[arm] = {
            "settings": list(arm_settings(arm)),
            "vs_exact": against_exact,
            "vs_fast": against_fast,
        }
    return {"study": PLAN, "size": size, "knobs": knobs}


#: The angle rows the amendments read.
ANGLE_ROWS = ("theta_max_phi65", "theta_sh_phi65")
#: The far-field arm of the second amendment.
FAR_FIELD_ARM = "fast_fe_far_field"


def _interval_side(row: dict[str, Any], least_blocks: int) -> str | None:
    """``"above"`` / ``"below"`` when the row's interval ``D -+ t se`` excludes 0 on that side,
    ``"contains 0"`` when it does not, None when the row has no estimate or fewer than
    ``least_blocks`` blocks with both estimates (not measured)."""
    if row["D"] is None or row["blocks"] < least_blocks:
        return None
    if row["low"] > 0.0:
        return "above"
    if row["high"] < 0.0:
        return "below"
    return "contains 0"


def _theta_sh_row(rows: list[dict[str, Any]]) -> dict[str, Any]:
    return next(row for row in rows if row["row"] == "theta_sh_phi65")


def _carries_shift(
    arm_vs_exact: list[dict[str, Any]],
    fast_vs_arm: list[dict[str, Any]],
    least_blocks: int,
    *,
    not_carried: str,
) -> str:
    """The amendments' rule for an arm that changes what may carry the fast backend's theta_sh
    shift: ``"carries the shift"`` when the arm's ``arm - exact`` interval contains 0 and ``fast -
    arm`` lies above 0; ``not_carried`` when ``arm - exact`` lies above 0 (the arm keeps the
    shift); ``"not resolved"`` otherwise; ``"not measured"`` below the least block count."""
    own = _interval_side(_theta_sh_row(arm_vs_exact), least_blocks)
    between = _interval_side(_theta_sh_row(fast_vs_arm), least_blocks)
    if own is None or between is None:
        return "not measured"
    if own == "contains 0" and between == "above":
        return "carries the shift"
    if own == "above":
        return not_carried
    return "not resolved"


def read_fresh(size: str = "n80_fresh") -> dict[str, Any]:
    """The second amendment's reading (plan, "Second amendment"): on the fresh seeds, ``fast -
    exact`` (the plan's rows and trend criterion: does the shift replicate?), ``far - exact`` and
    ``fast - far`` for the angle rows (``far`` = :data:`FAR_FIELD_ARM`: does the continuum far field
    carry the shift?), and ``fast - exact`` pooled over the n80 and the fresh blocks (no
    criterion). The three verdicts by the amendment's rules: ``replicates``, ``far_field`` and
    ``theta_sh_verdicts``. All blocks of the three arms must exist (and those of n80)."""
    if size != "n80_fresh":
        raise ValueError(f"read-fresh reads the size n80_fresh, got {size!r}")
    _, _, _, limits, least = SIZES[size]
    tables = _block_tables(size, ARMS + (FAR_FIELD_ARM,))
    earlier = _block_tables("n80", ARMS)
    angles = dict.fromkeys(ANGLE_ROWS)  # reported and read by the rules, no limit
    replicate = paired_blocks(tables["exact"], tables["fast"], limits, least)
    far_vs_exact = paired_blocks(tables["exact"], tables[FAR_FIELD_ARM], angles, least)
    fast_vs_far = paired_blocks(tables[FAR_FIELD_ARM], tables["fast"], angles, least)
    pooled_least = SIZES["n80"][4] + least  # the least counts of both parts (plan)
    pooled = paired_blocks(
        earlier["exact"] + tables["exact"],
        earlier["fast"] + tables["fast"],
        dict.fromkeys(limits),
        pooled_least,
    )

    fresh_side = _interval_side(_theta_sh_row(replicate), least)
    replicates = None if fresh_side is None else fresh_side == "above"
    far_field = _carries_shift(
        far_vs_exact, fast_vs_far, least, not_carried="not the continuum far field's"
    )
    pooled_side = _interval_side(_theta_sh_row(pooled), pooled_least)
    return {
        "study": PLAN,
        "size": size,
        "fast_vs_exact": replicate,
        "far_vs_exact": far_vs_exact,
        "fast_vs_far": fast_vs_far,
        "pooled_fast_vs_exact": pooled,
        "replicates": replicates,
        "far_field": far_field,
        "theta_sh_verdicts": replicates is False and pooled_side == "contains 0",
    }


#: The re-solve arm of the third amendment.
RESOLVE_ARM = "fast_resolve50"


def read_resolve(size: str) -> dict[str, Any]:
    """The third amendment's reading (plan, "Third amendment") at ``n80_fresh`` or ``n48``: the
    plan's rows of :data:`RESOLVE_ARM` against the exact tables with the size's limits, and
    ``fast - resolve`` for the angle rows; at ``n80_fresh`` the rule ``late_scatter`` ("carries
    the shift", "does not carry it", "not resolved" or "not measured") and whether the arm is
    faithful there by the trend limit; at ``n48`` whether it is faithful by the resolution
    limits. All blocks of the three arms must exist."""
    if size not in ("n80_fresh", "n48"):
        raise ValueError(f"read-resolve reads the sizes n80_fresh and n48, got {size!r}")
    _, _, _, limits, least = SIZES[size]
    tables = _block_tables(size, ARMS + (RESOLVE_ARM,))
    against_exact = paired_blocks(tables["exact"], tables[RESOLVE_ARM], limits, least)
    fast_vs_resolve = paired_blocks(
        tables[RESOLVE_ARM], tables["fast"], dict.fromkeys(ANGLE_ROWS), least
    )
    verdicts = [row["faithful"] for row in against_exact if limits[row["row"]] is not None]
    result: dict[str, Any] = {
        "study": PLAN,
        "size": size,
        "resolve_vs_exact": against_exact,
        "fast_vs_resolve": fast_vs_resolve,
        "faithful": None if None in verdicts else all(verdicts),
    }
    if size == "n80_fresh":
        result["late_scatter"] = _carries_shift(
            against_exact, fast_vs_resolve, least, not_carried="does not carry it"
        )
    return result


def _print_comparisons(result: dict[str, Any], keys: tuple[str, ...]) -> None:
    """A markdown table of the paired comparisons ``result[key]`` for each of ``keys``."""
    print("| comparison | row | blocks | D [interval] | limit | faithful |")
    print("|---|---|---|---|---|---|")
    for key in keys:
        for row in result[key]:
            cell = (
                "-"
                if row["D"] is None
                else f"{row['D']:+.3f} [{row['low']:+.3f}, {row['high']:+.3f}]"
            )
            limit = "-" if row["limit"] is None else f"{row['limit']:.3f}"
            verdict = {True: "yes", False: "no", None: "-"}[row["faithful"]]
            print(f"| {key} | {row['row']} | {row['blocks']} | {cell} | {limit} | {verdict} |")


def report(result: dict[str, Any], arguments) -> None:
    """Print a result of :func:`main`: the blocks made, or a reading as markdown tables."""
    if result.get("made") is not None:
        print(f"{result['size']} {result['arm']}: made blocks {result['made'] or 'none'}")
        return
    if result.get("resolve_vs_exact") is not None:
        _print_comparisons(result, ("resolve_vs_exact", "fast_vs_resolve"))
        print(f"faithful: {result['faithful']}; late scatter: {result.get('late_scatter', '-')}")
        return
    if result.get("far_field") is not None:
        _print_comparisons(
            result, ("fast_vs_exact", "far_vs_exact", "fast_vs_far", "pooled_fast_vs_exact")
        )
        print(
            f"replicates: {result['replicates']}; far field: {result['far_field']}; "
            f"theta_sh verdicts at n >= 160: {result['theta_sh_verdicts']}"
        )
        return
    if result.get("knobs") is not None:
        print("| arm | row | knob - exact [interval] | knob - fast [interval] |")
        print("|---|---|---|---|")
        for arm, knob in result["knobs"].items():
            for exact_row, fast_row in zip(knob["vs_exact"], knob["vs_fast"], strict=True):
                cells = [
                    "-"
                    if row["D"] is None
                    else f"{row['D']:+.3f} [{row['low']:+.3f}, {row['high']:+.3f}]"
                    for row in (exact_row, fast_row)
                ]
                print(f"| {arm} | {exact_row['row']} | {cells[0]} | {cells[1]} |")
        return
    print("| row | blocks | exact | D | t se | interval of D | limit | faithful |")
    print("|---|---|---|---|---|---|---|---|")
    for row in result["rows"]:
        if row["D"] is None:
            print(f"| {row['row']} | {row['blocks']} | - | - | - | - | - | not measured |")
            continue
        limit = "-" if row["limit"] is None else f"{row['limit']:.3f}"
        verdict = {True: "yes", False: "no", None: "no criterion"}[row["faithful"]]
        print(
            f"| {row['row']} | {row['blocks']} | {row['exact']:.3f} | {row['D']:+.3f} | "
            f"{row['t'] * row['se']:.3f} | [{row['low']:+.3f}, {row['high']:+.3f}] | {limit} "
            f"| {verdict} |"
        )
    print(
        f"{result['size']}: "
        + {True: "faithful", False: "not faithful", None: "not read"}[result["faithful"]]
    )


def block_study_main(argv, *, description: str, reads, sizes, arms, make_arm, report) -> int:
    """The command line of a paired-block study: ``make --size S --arm A --workdir DIR
    [--workers W]`` runs ``make_arm(S, A, DIR, W)``; an action of ``reads`` (``name ->
    reading(size)``) prints that reading (``report``); shared by this study's parts."""
    from studies.shared.runner import study_command

    def add_options(parser):
        parser.add_argument("action", choices=("make", *reads))
        parser.add_argument("--size", choices=sorted(sizes), required=True)
        parser.add_argument("--arm", choices=tuple(arms), help="make: which arm")
        parser.add_argument("--workdir", type=Path, help="make: folder of the run files")
        parser.add_argument("--workers", type=int, default=2, help="make: parallel runs")

    def run(arguments):
        if arguments.action in reads:
            return reads[arguments.action](arguments.size)
        if arguments.arm is None or arguments.workdir is None:
            raise ValueError("make needs --arm and --workdir")
        made = make_arm(arguments.size, arguments.arm, arguments.workdir, arguments.workers)
        return {"study": PLAN, "size": arguments.size, "arm": arguments.arm, "made": made}

    return study_command(
        argv,
        description=description,
        run=run,
        report=report,
        add_options=add_options,
        provenance_parameters=lambda result, arguments: {
            "study": PLAN,
            "size": arguments.size,
            "action": arguments.action,
        },
    )


def main(argv=None) -> int:
    """The study's command line (module docstring)."""
    return block_study_main(
        argv,
        description=__doc__.splitlines()[0],
        reads={
            "read": read,
            "read-knobs": read_knobs,
            "read-fresh": read_fresh,
            "read-resolve": read_resolve,
        },
        sizes=SIZES,
        arms=ARMS + tuple(KNOB_ARMS),
        make_arm=make,
        report=report,
    )


if __name__ == "__main__":
    raise SystemExit(main())
