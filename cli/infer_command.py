"""``mcepm infer``: local (phi, d) from a measured phi_r and the angles (or a known d or phi),
through the theory's s and the model's calibration of the measurement's geometry: a thin layer
over :func:`mcepm.infer` (:mod:`mcepm.inference`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mcepm.inference import DEFAULT_GEOMETRY, GEOMETRIES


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
        "--geometry",
        choices=GEOMETRIES,
        default=DEFAULT_GEOMETRY,
        help="geometry of the measurement, which picks the packaged calibration table: the "
        "biaxial sample (default: the experiment's plane-strain test) or the periodic cell",
    )
    infer.add_argument(
        "--table",
        type=Path,
        default=None,
        metavar="JSON",
        help="calibration table (default: the packaged quick-size table of --geometry; made by "
        "mcepm calibrate)",
    )
    infer.add_argument("--draws", type=int, default=2000, help="Monte Carlo draws (default 2000)")
    infer.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo")
    infer.add_argument("--json", type=Path, default=None, help="write the result as JSON")
    infer.set_defaults(handler=run_infer)


def _option(name: str) -> str:
    """The command-line option of an :func:`mcepm.infer` parameter (``phi_r`` -> ``--phi-r``)."""
    return "--" + name.replace("_", "-")


def run_infer(arguments: argparse.Namespace) -> int:
    """Print (and optionally write) the inferred local parameters (:func:`mcepm.infer`); exit 1
    when the inputs are inconsistent (with the theory or the calibration)."""
    from mcepm.common.atomic import atomic_output_path, check_writable
    from mcepm.inference import check_inputs, infer

    inputs = {
        key: getattr(arguments, key)
        for key in (
            "phi_r",
            "phi_r_se",
            "theta_max",
            "theta_max_se",
            "theta_sh",
            "theta_sh_se",
            "dilatancy",
            "phi",
            "geometry",
            "draws",
            "seed",
        )
    }
    check_inputs(**inputs, name=_option)  # errors name the options, before any work
    if arguments.json is not None:
        check_writable(arguments.json, name="--json")
    result = infer(**inputs, table=arguments.table)
    local = result.local
    if result.s is not None:
        print(f"s = sin(phi) + d = {result.s:.4f} +- {result.s_se:.4f} (theory, from the angles)")
    if local.phi_deg is None:
        print("phi, d: no solution in the calibrated range")
    else:
        print(
            f"phi = {local.phi_deg:.2f} deg, 90% [{local.phi_ci[0]:.2f}, {local.phi_ci[1]:.2f}]"
            if None not in local.phi_ci
            else f"phi = {local.phi_deg:.2f} deg"
        )
        print(
            f"d   = {local.dilatancy:.3f}, 90% [{local.dilatancy_ci[0]:.3f}, "
            f"{local.dilatancy_ci[1]:.3f}]"
            if None not in local.dilatancy_ci
            else f"d   = {local.dilatancy:.3f}"
        )
        print(
            f"({local.no_solution_fraction:.1%} of {arguments.draws} draws had no solution in "
            "the calibrated range)"
        )
    for note in result.notes:
        print(f"note: {note}")
    provenance = result.calibration
    digest = str(provenance.get("spec_sha256"))[:12]
    print(
        f"calibration ({result.geometry}): {provenance.get('spec', '?')} (sha256 {digest}), "
        f"reduced at {str(provenance.get('git_revision'))[:12]}"
    )
    if arguments.json is not None:
        payload = {"inputs": inputs, **result.as_dict()}
        with atomic_output_path(arguments.json) as temporary:
            temporary.write_text(json.dumps(payload, indent=1, default=str) + "\n")
        print(f"wrote {arguments.json}")
    return 0 if result.consistent else 1
