"""``mcepm infer``: local (phi, d) from a measured phi_r and the angles (or a known d or phi),
through the theory's s and the model's calibration
(:mod:`mcepm.validation.inverse.local_inference`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(commands) -> None:
    """Add the ``infer`` command to the top-level sub-parsers."""
    infer = commands.add_parser(
        "infer",
        help="local friction phi and dilatancy d from a measured phi_r and the angles "
        "(or a known d or phi), via the model's calibration table",
    )
    infer.add_argument(
        "--phi-r",
        type=float,
        required=True,
        help="measured residual (macroscopic) friction angle, degrees",
    )
    infer.add_argument(
        "--phi-r-se", type=float, default=0.0, help="its standard error, degrees (default 0: exact)"
    )
    for name, label in (("theta-max", "theta_max"), ("theta-sh", "theta_sh")):
        infer.add_argument(f"--{name}", type=float, default=None, help=f"measured {label}, deg")
        infer.add_argument(
            f"--{name}-se", type=float, default=None, help=f"standard error of {label}, degrees"
        )
    which = infer.add_mutually_exclusive_group()
    which.add_argument(
        "--dilatancy",
        type=float,
        default=None,
        help="known dilatancy d (instead of the angles): infer phi",
    )
    which.add_argument(
        "--phi",
        type=float,
        default=None,
        help="known local friction angle, degrees (instead of the angles): infer d",
    )
    infer.add_argument(
        "--table",
        type=Path,
        default=None,
        metavar="JSON",
        help="calibration table (default: the packaged quick-size table; made by mcepm calibrate)",
    )
    infer.add_argument("--draws", type=int, default=2000, help="Monte Carlo draws (default 2000)")
    infer.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo")
    infer.add_argument("--json", type=Path, default=None, help="write the result as JSON")
    infer.set_defaults(handler=run_infer)


def run_infer(arguments: argparse.Namespace) -> int:
    """Print (and optionally write) the inferred local parameters; exit 1 when the inputs are
    inconsistent (with the theory or the calibration)."""
    import numpy as np

    from mcepm.common.atomic import atomic_output_path, check_writable
    from mcepm.theory import infer_friction
    from mcepm.theory.arguments import phi_radians, require_finite
    from mcepm.theory.inverse import SE_RANGE_DEG
    from mcepm.validation.inverse.calibration import load_table
    from mcepm.validation.inverse.local_inference import PHI_R_SE_MAX, infer_local

    angles = arguments.theta_max is not None or arguments.theta_sh is not None
    if angles and (arguments.dilatancy is not None or arguments.phi is not None):
        raise ValueError(
            "give the angles, or --dilatancy, or --phi (the angles already fix s = sin(phi) + d)"
        )
    if not angles and arguments.dilatancy is None and arguments.phi is None:
        raise ValueError(
            "phi_r alone leaves a curve of (phi, d): give --theta-max/--theta-sh, "
            "--dilatancy or --phi"
        )
    if arguments.draws < 1:
        raise ValueError(f"--draws must be >= 1, got {arguments.draws}")
    if arguments.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {arguments.seed}")
    phi_radians(arguments.phi_r, "--phi-r")
    if arguments.phi is not None:
        phi_radians(arguments.phi, "--phi")
    for option, value, (low, high) in (
        ("--phi-r-se", arguments.phi_r_se, (0.0, PHI_R_SE_MAX)),
        ("--theta-max-se", arguments.theta_max_se, SE_RANGE_DEG),
        ("--theta-sh-se", arguments.theta_sh_se, SE_RANGE_DEG),
    ):  # ranges in which the arithmetic stays finite (1e300 overflowed, 1e-300 divided by 0)
        if value is not None and not low <= require_finite(option, value) <= high:
            raise ValueError(f"{option} must lie in [{low:g}, {high:g}] degrees, got {value!r}")
    if arguments.dilatancy is not None:
        require_finite("--dilatancy", arguments.dilatancy)
    if arguments.json is not None:
        check_writable(arguments.json, name="--json")
    table = load_table(arguments.table)
    notes, theory = [], None
    s = s_se = None
    if angles:
        theory = infer_friction(
            arguments.theta_max,
            arguments.theta_sh,
            theta_max_se=arguments.theta_max_se,
            theta_sh_se=arguments.theta_sh_se,
        )
        s, s_se = theory.s.value, theory.s.se
        notes += list(theory.notes)
    result = infer_local(
        arguments.phi_r,
        arguments.phi_r_se,
        table,
        np.random.default_rng(arguments.seed),
        s=s,
        s_se=s_se or 0.0,
        dilatancy=arguments.dilatancy,
        phi_deg=arguments.phi,
        n_draws=arguments.draws,
    )
    notes += list(result.notes)
    if s is not None:
        print(f"s = sin(phi) + d = {s:.4f} +- {s_se:.4f} (theory, from the angles)")
    if result.phi_deg is None:
        print("phi, d: no solution in the calibrated range")
    else:
        print(
            f"phi = {result.phi_deg:.2f} deg, 90% [{result.phi_ci[0]:.2f}, {result.phi_ci[1]:.2f}]"
            if None not in result.phi_ci
            else f"phi = {result.phi_deg:.2f} deg"
        )
        print(
            f"d   = {result.dilatancy:.3f}, 90% [{result.dilatancy_ci[0]:.3f}, "
            f"{result.dilatancy_ci[1]:.3f}]"
            if None not in result.dilatancy_ci
            else f"d   = {result.dilatancy:.3f}"
        )
        print(
            f"({result.no_solution_fraction:.1%} of {arguments.draws} draws had no solution in "
            "the calibrated range)"
        )
    for note in notes:
        print(f"note: {note}")
    provenance = table.provenance
    digest = str(provenance.get("spec_sha256"))[:12]
    print(
        f"calibration: {provenance.get('spec', '?')} (sha256 {digest}), "
        f"reduced at {str(provenance.get('git_revision'))[:12]}"
    )
    if arguments.json is not None:
        payload = {
            "inputs": {
                k: getattr(arguments, k)
                for k in (
                    "phi_r",
                    "phi_r_se",
                    "theta_max",
                    "theta_max_se",
                    "theta_sh",
                    "theta_sh_se",
                    "dilatancy",
                    "phi",
                    "draws",
                    "seed",
                )
            },
            "theory": None if theory is None else theory.as_dict(),
            "local": result.as_dict(),
            "notes": notes,
            "calibration_provenance": provenance,
        }
        with atomic_output_path(arguments.json) as temporary:
            temporary.write_text(json.dumps(payload, indent=1, default=str) + "\n")
        print(f"wrote {arguments.json}")
    inconsistent = result.phi_deg is None or (theory is not None and theory.consistent is False)
    return 1 if inconsistent else 0
