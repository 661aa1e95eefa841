"""``mcepm theory derive``, ``mcepm theory angles`` and ``mcepm theory infer``."""

from __future__ import annotations

import argparse
import json


def register(commands) -> None:
    """Add the ``theory`` command group to the top-level sub-parsers."""
    theory = commands.add_parser("theory", help="symbolic derivation and characteristic angles")
    actions = theory.add_subparsers(dest="theory_command", required=True, metavar="ACTION")

    derive = actions.add_parser(
        "derive", help="print the derivation chain (exit 1 if a symbolic check fails)"
    )
    derive.add_argument("--latex", action="store_true", help="print LaTeX instead of pretty text")
    derive.set_defaults(handler=run_derive)

    angles = actions.add_parser(
        "angles", help="theta_max, theta_sh and theta_MC for a friction angle"
    )
    angles.add_argument(
        "--phi", type=float, required=True, help="local friction angle, degrees [0, 90]"
    )
    angles.add_argument(
        "--dilatancy",
        type=float,
        default=0.0,
        help="ratio eps_v*/(2 eps*) of volumetric to shear transformation strain",
    )
    angles.add_argument(
        "--phi-r",
        type=float,
        default=None,
        help="macroscopic friction angle for theta_MC, degrees (default: --phi)",
    )
    angles.add_argument("--json", action="store_true", help="print one JSON object")
    angles.set_defaults(handler=run_angles)

    infer = actions.add_parser(
        "infer", help="s = sin(phi) + d (and phi or d) from measured theta_max and/or theta_sh"
    )
    for name, label in (("theta-max", "theta_max"), ("theta-sh", "theta_sh")):
        infer.add_argument(f"--{name}", type=float, default=None, help=f"measured {label}, degrees")
        infer.add_argument(
            f"--{name}-se", type=float, default=None, help=f"standard error of {label}, degrees"
        )
        infer.add_argument(
            f"--{name}-interval",
            type=float,
            nargs=2,
            default=None,
            metavar=("LOW", "HIGH"),
            help=f"90%% interval of {label} instead of its standard error",
        )
    which = infer.add_mutually_exclusive_group()
    which.add_argument("--dilatancy", type=float, default=None, help="known d: infer phi")
    which.add_argument("--phi", type=float, default=None, help="known phi (degrees): infer d")
    infer.add_argument("--level", type=float, default=0.9, help="interval level (default 0.9)")
    infer.add_argument("--json", action="store_true", help="print one JSON object")
    infer.set_defaults(handler=run_infer)


def run_derive(arguments: argparse.Namespace) -> int:
    """Print every derivation step; return 1 if any symbolic check failed."""
    from mcepm.theory.derivation import STEPS, format_step

    failed = []
    for build in STEPS:
        step = build()
        print(format_step(step, latex=arguments.latex), flush=True)
        failed.extend(name for name, ok in step.checks.items() if not ok)
    if failed:
        print(f"FAILED symbolic checks: {', '.join(failed)}")
        return 1
    print("All symbolic checks passed.")
    return 0


def angle_table(phi_deg: float, dilatancy: float, phi_r_deg: float | None) -> dict[str, float]:
    """The JSON record of ``mcepm theory angles`` (keys fixed: used by acceptance checks)."""
    from mcepm.theory import theta_max, theta_mc, theta_sh

    phi_r = phi_deg if phi_r_deg is None else phi_r_deg
    return {
        "phi_deg": phi_deg,
        "dilatancy": dilatancy,
        "theta_max_deg": theta_max(phi_deg, dilatancy),
        "theta_sh_deg": theta_sh(phi_deg, dilatancy),
        "phi_r_deg": phi_r,
        "theta_mc_deg": theta_mc(phi_r),
    }


def run_angles(arguments: argparse.Namespace) -> int:
    """Print the angles as a table or as JSON."""
    from mcepm.theory.arguments import phi_radians, require_finite

    phi_radians(arguments.phi, "--phi", include_90=True)
    require_finite("--dilatancy", arguments.dilatancy)
    if arguments.phi_r is not None:
        phi_radians(arguments.phi_r, "--phi-r")
    elif arguments.phi >= 90.0:  # theta_MC = 45 + phi_r/2 needs phi_r < 90
        raise ValueError(
            f"--phi-r defaults to --phi = {arguments.phi:g}, but theta_MC needs phi_r in [0, 90) "
            "degrees: give --phi-r"
        )
    table = angle_table(arguments.phi, arguments.dilatancy, arguments.phi_r)
    if arguments.json:
        print(json.dumps(table))
        return 0
    print(f"phi = {table['phi_deg']:g} deg, dilatancy eps_v*/(2 eps*) = {table['dilatancy']:g}")
    print(f"  theta_max = {table['theta_max_deg']:.2f} deg   (correlation peak, eq:thetaMaxDilt)")
    print(f"  theta_sh  = {table['theta_sh_deg']:.2f} deg   (slip-line band, eq:thetaSHDilt)")
    hint = "" if arguments.phi_r is not None else "; --phi-r sets the macroscopic angle"
    print(
        f"  theta_MC  = {table['theta_mc_deg']:.2f} deg   (45 + phi_r/2 with phi_r = "
        f"{table['phi_r_deg']:g} deg{hint})"
    )
    return 0


#: infer_friction's argument names, longest first, and this command's options for them.
_INFER_OPTIONS = {
    name: "--" + name.replace("_", "-")
    for name in (
        "theta_max_interval",
        "theta_sh_interval",
        "theta_max_se",
        "theta_sh_se",
        "theta_max",
        "theta_sh",
        "dilatancy",
        "level",
        "phi",
    )
}


def _option_names(message: str) -> str:
    """``message`` of :func:`~mcepm.theory.inverse.infer_friction` with its argument names
    spelled as this command's options (``theta_max_se`` -> ``--theta-max-se``)."""
    import re

    pattern = "|".join(_INFER_OPTIONS)
    return re.sub(rf"(?<![\w(-])({pattern})(?![\w])", lambda m: _INFER_OPTIONS[m[1]], message)


def run_infer(arguments: argparse.Namespace) -> int:
    """Print what the measured angles say about the local friction (exit 0; bad input exits 2)."""
    from mcepm.theory.arguments import require_finite
    from mcepm.theory.inverse import SE_RANGE_DEG, infer_friction

    low, high = SE_RANGE_DEG
    for option in ("--theta-max-se", "--theta-sh-se"):  # named as given (1e300 overflowed)
        value = getattr(arguments, option[2:].replace("-", "_"))
        if value is not None and not low <= require_finite(option, value) <= high:
            raise ValueError(f"{option} must lie in [{low:g}, {high:g}] degrees, got {value!r}")
    try:
        result = infer_friction(
            arguments.theta_max,
            arguments.theta_sh,
            theta_max_se=arguments.theta_max_se,
            theta_sh_se=arguments.theta_sh_se,
            theta_max_interval=arguments.theta_max_interval,
            theta_sh_interval=arguments.theta_sh_interval,
            dilatancy=arguments.dilatancy,
            phi=arguments.phi,
            level=arguments.level,
        )
    except ValueError as error:  # name the options as they were given
        raise ValueError(_option_names(str(error))) from None
    if arguments.json:
        print(json.dumps(result.as_dict()))
        return 0
    level = f"{result.level:.0%}"

    def line(label, estimate, unit=""):
        if estimate is None:
            return
        low, high = estimate.interval
        print(f"  {label:<34} {estimate.value:8.4f}{unit}  {level} [{low:.4f}, {high:.4f}]")

    print("s = sin(phi) + d from cos 2theta_max = -s/4 and cos 2theta_sh = -s/2:")
    line("s from theta_max", result.s_from_theta_max)
    line("s from theta_sh", result.s_from_theta_sh)
    line("s (combined)", result.s)
    if result.consistency is not None:
        verdict = "consistent" if result.consistent else "INCONSISTENT"
        line("cos 2theta_sh - 2 cos 2theta_max", result.consistency)
        print(f"  {'':<34} theory 0: {verdict}")
    line("phi (given d)", result.phi_deg, " deg")
    line("d (given phi)", result.dilatancy)
    for note in result.notes:
        print(f"  note: {note}")
    return 0
