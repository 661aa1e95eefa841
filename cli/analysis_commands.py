"""``mcepm analyze`` (observables of run files) and ``mcepm validate`` (the acceptance suite)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mcepm.sim.presets import preset_names


def register(commands) -> None:
    """Add the ``analyze`` and ``validate`` commands to the top-level sub-parsers."""
    analyze = commands.add_parser(
        "analyze", help="observables of run files: stress-strain, theta_max, theta_sh, envelope"
    )
    analyze.add_argument("runs", nargs="+", type=Path, metavar="RUN.h5", help="run files")
    analyze.add_argument("--json", type=Path, help="write the rows and per-run summaries as JSON")
    analyze.add_argument(
        "--n-boot", type=int, default=400, help="bootstrap resamples (default 400)"
    )
    analyze.add_argument("--seed", type=int, default=0, help="seed of the bootstrap")
    analyze.set_defaults(handler=run_analyze)

    validate = commands.add_parser(
        "validate", help="run the validation suite (simulations cached in --workdir)"
    )
    validate.add_argument("--preset", choices=preset_names("suite"), default="quick")
    validate.add_argument("--json", type=Path, help="write the table as JSON")
    validate.add_argument(
        "--workdir",
        type=Path,
        default=None,
        help="folder of cached run files (default: the run cache shared with "
        "mcepm figures, $MCEPM_CACHE or ~/.cache/mcepm/runs)",
    )
    validate.add_argument("--workers", type=int, default=2, help="parallel simulations (default 2)")
    validate.add_argument(
        "--only",
        default=None,
        help="comma-separated row families (far_field, theta_max_phi65, "
        "theta_max_phi30, theta_max_phi0, theta_max_phi65_dilatancy0.2, "
        "theta_sh_phi65, theta_sh_phi65_dilatancy0.2, theta_sh_phi30, "
        "stress_strain, envelope, angle_consistency_phi65, "
        "angle_consistency_phi30, inverse_roundtrip; the biaxial sample: "
        "theta_sh_biaxial_phi65, theta_sh_biaxial_phi30, theta_max_biaxial_phi65, "
        "phi_r_biaxial, theta_max_biaxial_phi30, angle_consistency_biaxial_phi65, "
        "angle_consistency_biaxial_phi30, or 'biaxial' for these seven); default: all of "
        "them (--preset biaxial_quick / biaxial_paper: the biaxial ones)",
    )
    validate.add_argument(
        "--samples",
        type=int,
        default=None,
        help="override the samples per beta (and per envelope pressure)",
    )
    validate.add_argument(
        "--betas", default=None, help="override the loading angles, comma-separated degrees"
    )
    validate.add_argument("--n", type=int, default=None, help="override the mesh resolution")
    validate.add_argument(
        "--biaxial-n",
        type=int,
        default=None,
        help="override the biaxial sample's resolution (elements across W)",
    )
    validate.add_argument(
        "--seed",
        type=int,
        default=None,
        help="first seed of every run group and the bootstrap's seed (default 0): "
        "a fresh seed repeats the suite on new samples",
    )
    validate.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.NAME=VALUE",
        dest="overrides",
        help="change a model parameter of every simulated run, e.g. "
        "material.stress_drop=0.5 (repeatable; VALUE is a TOML value or a "
        "bare word); not the plan's own size, pressure, loading angle, "
        "strain, friction, dilatancy or seed",
    )
    validate.add_argument(
        "--exclude-tension",
        action="store_true",
        help="leave events that start at p < 0 out of the activity maps (the "
        "sim's tension rule; default: all events count)",
    )
    validate.add_argument(
        "--register",
        type=Path,
        default=None,
        metavar="TOML",
        help="register of known deviations (default: the packaged validation/expected.toml)",
    )
    validate.add_argument(
        "--ledger",
        type=Path,
        default=None,
        metavar="DIR",
        help="folder of reduced runs (mcepm.validation.suite.ledger): runs found there are not run "
        "again, new ones are added, and every row is made from the ledger (theta_sh, "
        "stress-strain, envelope and biaxial theta_sh / phi_r families only); lets a study's "
        "runs be made over several days or machines",
    )
    validate.set_defaults(handler=run_validate)

    calibrate = commands.add_parser(
        "calibrate",
        help="reduce a calibration sweep to the table of phi_r, c_r, theta_max, "
        "theta_sh per local (phi, d)",
    )
    calibrate.add_argument(
        "spec",
        type=Path,
        metavar="SPEC.toml",
        help="the sweep spec (e.g. examples/calibration.toml)",
    )
    calibrate.add_argument(
        "--sweep",
        type=Path,
        required=True,
        metavar="DIR",
        help="the sweep's output folder (mcepm sweep SPEC --out DIR); runs "
        "missing there are made first (on a local Dask cluster)",
    )
    calibrate.add_argument(
        "--workers", type=int, default=2, help="worker processes for missing runs (default 2)"
    )
    calibrate.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="JSON",
        help="where to write the table (checked writable before any work)",
    )
    calibrate.add_argument("--n-boot", type=int, default=400, help="bootstrap resamples")
    calibrate.add_argument("--seed", type=int, default=0, help="seed of the bootstrap")
    calibrate.set_defaults(handler=run_calibrate)


def analyze_runs(paths, *, n_boot: int = 400, seed: int = 0):
    """Rows and per-run summaries of run files
    (:func:`mcepm.validation.suite.analysis.analyse_runs`)."""
    from mcepm.validation.suite.analysis import analyse_runs

    analysis = analyse_runs(list(paths), n_boot=n_boot, seed=seed)
    return list(analysis.rows), list(analysis.summaries)


def run_analyze(arguments: argparse.Namespace) -> int:
    """Print the per-run summaries and the table; optionally write JSON."""
    from mcepm.common import check_writable
    from mcepm.validation.suite.report import format_table, write_table_json

    if arguments.n_boot < 1:
        raise ValueError(f"--n-boot must be >= 1, got {arguments.n_boot}")
    if arguments.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {arguments.seed}")
    if arguments.json is not None:
        check_writable(arguments.json, name="--json")  # before the analysis, not after it
    rows, summaries = analyze_runs(arguments.runs, n_boot=arguments.n_boot, seed=arguments.seed)
    print("run  beta  seed  sigma_peak  eps_y  eps_peak/eps_y  sigma_r  persistence")
    for s in summaries:
        persistence = "-" if s["persistence"] is None else f"{s['persistence']:.3f}"
        print(
            f"{s['run']}  {s['beta_deg']:g}  {s['seed']}  {s['sigma_peak']:.4g}  "
            f"{s['eps_y']:.4g}  {s['peak_strain_over_eps_y']:.3g}  {s['sigma_r']:.4g}  "
            f"{persistence}"
        )
    print()
    print(format_table(rows))
    if arguments.json is not None:
        write_table_json(
            arguments.json,
            rows,
            parameters={"runs": [str(p) for p in arguments.runs]},
            seed=arguments.seed,
            extra={"runs": summaries},
        )
        print(f"wrote {arguments.json}")
    return 0


def _complete_sweep(spec: Path, folder: Path, workers: int) -> None:
    """Make the runs of ``spec`` missing in ``folder`` (as ``mcepm sweep`` would), so that one
    command regenerates the calibration table; ValueError if any run fails."""
    from mcepm.sim.simulation import parameters_hash
    from mcepm.sweep import load_spec, run_sweep

    runs = load_spec(spec).runs()
    missing = [
        run for run in runs if not (folder / f"run-{parameters_hash(run.parameters)}.h5").is_file()
    ]
    if not missing:
        return
    print(
        f"mcepm calibrate: {len(missing)} of {len(runs)} runs missing in {folder}: running them",
        file=sys.stderr,
    )
    result = run_sweep(
        [r.parameters for r in missing], folder, workers=workers, labels=[r.varied for r in missing]
    )
    if not result.ok:
        raise ValueError(
            f"{len(result.failed)} calibration runs failed "
            f"(see {folder}/index.json); run the command again to retry them"
        )


def run_calibrate(arguments: argparse.Namespace) -> int:
    """Reduce the sweep of ``arguments.spec`` (every run must be there) and write the table."""
    from mcepm.common.atomic import check_folder, check_writable
    from mcepm.validation.inverse.calibration import sweep_run_files, write_table
    from mcepm.validation.suite.analysis import calibrate

    if not arguments.spec.is_file():
        raise ValueError(
            f"spec: {arguments.spec} is a folder, not a sweep spec file"
            if arguments.spec.is_dir()
            else f"spec: {arguments.spec} does not exist"
        )
    check_writable(arguments.out, name="--out")
    check_folder(arguments.sweep, name="--sweep")
    if arguments.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {arguments.workers}")
    _complete_sweep(arguments.spec, arguments.sweep, arguments.workers)
    paths, record = sweep_run_files(arguments.spec, arguments.sweep)
    table = calibrate(paths, n_boot=arguments.n_boot, seed=arguments.seed, provenance=record)
    print(
        "phi    d     n_runs  phi_r [90%]               c_r [90%]              theta_max  theta_sh"
    )

    def fmt(value, ci=None, digits=4):
        if value is None:
            return "-"
        text = f"{value:.{digits}g}"
        if ci is not None and None not in ci:
            text += f" [{ci[0]:.{digits}g}, {ci[1]:.{digits}g}]"
        return text

    for point in table.points:
        print(
            f"{point.phi_deg:<6g} {point.dilatancy:<5g} {point.n_runs:<7d} "
            f"{fmt(point.phi_r_deg, point.phi_r_ci):<25s} {fmt(point.c_r, point.c_r_ci, 3):<22s} "
            f"{fmt(point.theta_max_deg):<10s} {fmt(point.theta_sh_deg)}"
        )
    write_table(table, arguments.out)
    print(f"wrote {arguments.out}")
    return 0


def parse_assignment(text: str) -> tuple[str, object]:
    """``"section.name=VALUE"`` -> ``("section.name", value)``: VALUE read as a TOML value
    (``0.5``, ``true``, ``[1, 2]``, ``"x"``), else kept as the bare string (``overdamped``)."""
    import tomllib

    name, equals, value_text = text.partition("=")
    name, value_text = name.strip(), value_text.strip()
    if not equals or not name or not value_text:
        raise ValueError(f"--set expects SECTION.NAME=VALUE, got {text!r}")
    try:
        value = tomllib.loads(f"value = {value_text}")["value"]
    except tomllib.TOMLDecodeError:
        value = value_text
    if isinstance(value, list):
        value = tuple(value)
    return name, value


def run_validate(arguments: argparse.Namespace) -> int:
    """Run the suite, print the table and the runtime; exit 0 iff every row has its registered
    verdict (:mod:`mcepm.validation.suite.expected`), 1 if one differs, 2 if a run failed. A thin
    layer over :func:`mcepm.validation.suite.validate.validate` (``mcepm.validate``)."""
    import dataclasses

    from mcepm.common import check_folder, check_writable
    from mcepm.validation.suite.expected import load_register
    from mcepm.validation.suite.report import write_table_json
    from mcepm.validation.suite.validate import suite_preset, validate

    betas = None
    if arguments.betas is not None:
        try:
            betas = tuple(float(b) for b in arguments.betas.split(",") if b.strip())
        except ValueError:
            raise ValueError(
                f"--betas must be comma-separated numbers, got {arguments.betas!r}"
            ) from None
        if not betas:
            raise ValueError(
                f"--betas must name at least one loading angle, got {arguments.betas!r}"
            )
    for flag, value, low in (
        ("--samples", arguments.samples, 1),
        ("--seed", arguments.seed, 0),
        ("--workers", arguments.workers, 1),
    ):
        if value is not None and value < low:
            raise ValueError(f"{flag} must be >= {low}, got {value}")
    if arguments.json is not None:
        check_writable(arguments.json, name="--json")  # before the runs, not after them
    if arguments.workdir is not None:
        check_folder(arguments.workdir, name="--workdir")
    overrides = tuple(parse_assignment(text) for text in arguments.overrides or ())
    preset = suite_preset(
        arguments.preset,
        samples=arguments.samples,
        betas=betas,
        n=arguments.n,
        biaxial_n=arguments.biaxial_n,
        seed=arguments.seed,
        overrides=overrides,
    )
    register = load_register(arguments.register)  # a bad register fails before any run
    only = None if arguments.only is None else arguments.only.split(",")
    report = validate(
        preset,
        only=only,
        workdir=arguments.workdir,
        workers=arguments.workers,
        register=register,
        exclude_tension=arguments.exclude_tension,
        ledger=arguments.ledger,
    )
    assessment = report.assessment
    print(report.table())
    print()
    print(
        f"preset {preset.name}: {report.n_runs} runs, {report.runtime_s:.0f} s wall "
        f"({arguments.workers} worker(s)), work folder {report.workdir}"
    )
    if preset.overrides:
        print("overrides: " + ", ".join(f"{name} = {value!r}" for name, value in preset.overrides))
    for error in report.errors:
        print(f"run failed: {error}", file=sys.stderr)
    if arguments.json is not None:
        write_table_json(
            arguments.json,
            list(report.rows),
            parameters=dataclasses.asdict(preset),
            seed=preset.seed,
            extra=report.json_extra(),
        )
        print(f"wrote {arguments.json}")
    summary = assessment.summary()
    if summary:
        print(summary)
    status = assessment.exit_status
    print(
        {
            0: "every row has its registered verdict (validation/expected.toml)",
            1: "a verdict differs from the register (validation/expected.toml): see UNEXPECTED",
            2: "runs failed: the table is incomplete",
        }[status]
    )
    return status
