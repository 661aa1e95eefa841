"""``mcepm theory derive`` and ``mcepm theory angles``."""
from __future__ import annotations

import argparse
import json


def register(commands) -> None:
    """Add the ``theory`` command group to the top-level sub-parsers."""
    theory = commands.add_parser("theory", help="symbolic derivation and characteristic angles")
    actions = theory.add_subparsers(dest="theory_command", required=True, metavar="ACTION")

    derive = actions.add_parser(
        "derive", help="print the derivation chain (exit 1 if a symbolic check fails)")
    derive.add_argument("--latex", action="store_true", help="print LaTeX instead of pretty text")
    derive.set_defaults(handler=run_derive)

    angles = actions.add_parser("angles", help="theta_max, theta_sh and theta_MC for a friction angle")
    angles.add_argument("--phi", type=float, required=True, help="local friction angle, degrees [0, 90]")
    angles.add_argument("--dilatancy", type=float, default=0.0,
                        help="ratio eps_v*/(2 eps*) of volumetric to shear transformation strain")
    angles.add_argument("--phi-r", type=float, default=None,
                        help="macroscopic friction angle for theta_MC, degrees (default: --phi)")
    angles.add_argument("--json", action="store_true", help="print one JSON object")
    angles.set_defaults(handler=run_angles)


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
    table = angle_table(arguments.phi, arguments.dilatancy, arguments.phi_r)
    if arguments.json:
        print(json.dumps(table))
        return 0
    print(f"phi = {table['phi_deg']:g} deg, dilatancy eps_v*/(2 eps*) = {table['dilatancy']:g}")
    print(f"  theta_max = {table['theta_max_deg']:.2f} deg   (correlation peak, eq:thetaMaxDilt)")
    print(f"  theta_sh  = {table['theta_sh_deg']:.2f} deg   (slip-line band, eq:thetaSHDilt)")
    hint = "" if arguments.phi_r is not None else "; --phi-r sets the macroscopic angle"
    print(f"  theta_MC  = {table['theta_mc_deg']:.2f} deg   (45 + phi_r/2 with phi_r = "
          f"{table['phi_r_deg']:g} deg{hint})")
    return 0
