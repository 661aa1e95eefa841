"""``mcepm run`` (one simulation to an HDF5 file, progress bar, ``--resume``) and ``mcepm export``
(a run's snapshots to VTK/XDMF for ParaView, its active sites to extended XYZ for OVITO)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mcepm.sim.parameters import NEAR_FIELD_CONSTRUCTIONS, PRESET_NAMES, RESPONSE_BACKENDS

MAX_XYZ_FRAMES = 100_000
"""Most frames ``mcepm export --out X.xyz`` writes (a too-fine ``--strain-bin`` is refused)."""


def register(commands) -> None:
    """Add the ``run`` command to the top-level sub-parsers."""
    run = commands.add_parser("run", help="run one simulation of the FEM Mohr-Coulomb model")
    run.add_argument(
        "--config", type=Path, help="TOML file of parameters (see mcepm.sim.parameters)"
    )
    run.add_argument(
        "--preset",
        choices=PRESET_NAMES,
        default=None,
        help="base parameters (default: quick unless --config is given)",
    )
    run.add_argument("--pressure", type=float, help="confining pressure p, units of mean cohesion")
    run.add_argument("--phi", type=float, help="local friction angle, degrees [0, 90)")
    run.add_argument("--dilatancy", type=float, help="local dilatancy d (eps_v = 2 d |d eps_p|)")
    run.add_argument("--seed", type=int, help="random seed (mesh, material, preparation)")
    run.add_argument("--n", type=int, help="mesh resolution: h = L/n, about 2 n^2 elements")
    run.add_argument("--beta", type=float, help="loading-axis angle relative to the box, degrees")
    run.add_argument("--protocol", choices=("overdamped", "quasistatic"))
    run.add_argument(
        "--geometry",
        choices=("periodic", "biaxial"),
        default=None,
        help="periodic cell or the biaxial test's sample between platens under a "
        "confining membrane (default: the preset's, periodic except biaxial_quick and "
        "biaxial_paper)",
    )
    run.add_argument("--aspect", type=float, help="biaxial: sample height / width (default 2)")
    run.add_argument(
        "--platens",
        choices=("frictionless", "rough"),
        default=None,
        help="biaxial: platen contact (default frictionless)",
    )
    run.add_argument(
        "--backend",
        choices=RESPONSE_BACKENDS,
        default=None,
        help="stress response: exact (default) or a named approximation: near_field "
        "(exact within dynamics.near_radius mesh spacings, the far field up to "
        "dynamics.far_field_interval - 1 sub-steps late; mcepm.sim.near_field) or "
        "continuum_far_field (periodic cell: the late far field from the "
        "continuum kernel by FFT; mcepm.sim.far_grid) or coarse_far_field (either "
        "geometry: the late far field from one solve on a mesh dynamics.coarse_factor "
        "times coarser; mcepm.sim.coarse_far_field)",
    )
    run.add_argument(
        "--near-fields",
        choices=NEAR_FIELD_CONSTRUCTIONS,
        default=None,
        help="near-field backends: make each near field when its element first yields "
        "(on_demand, default) or all before the run by probing (periodic cell, or "
        "either geometry with coarse_far_field; mcepm.sim.probing)",
    )
    run.add_argument(
        "--strain-max",
        type=float,
        help="final shear strain, or axial shortening of a biaxial sample (absolute)",
    )
    run.add_argument("--out", type=Path, required=True, help="output HDF5 file (.h5)")
    run.add_argument("--resume", action="store_true", help="continue from the checkpoint of --out")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(handler=run_command)

    export = commands.add_parser("export", help="export snapshots (VTK/XDMF) or active sites (XYZ)")
    export.add_argument("run_file", type=Path, help="a run file written by mcepm run")
    export.add_argument(
        "--out",
        type=Path,
        required=True,
        help="output: .vtu/.vtk/.xdmf (a snapshot) or .xyz (active sites)",
    )
    export.add_argument(
        "--snapshot",
        type=int,
        default=-1,
        help="snapshot index for VTK/XDMF (default: the final state)",
    )
    export.add_argument(
        "--strain-bin",
        type=float,
        default=None,
        help="XYZ: width of the strain bins of one frame each (default: 0.05 eps_y; at most "
        f"{MAX_XYZ_FRAMES} frames)",
    )
    export.set_defaults(handler=export_command)


_OVERRIDES = {
    "pressure": "loading__pressure",
    "phi": "material__phi_deg",
    "dilatancy": "material__dilatancy",
    "n": "mesh__n",
    "beta": "loading__beta_deg",
    "protocol": "dynamics__protocol",
    "strain_max": "loading__strain_max",
    "aspect": "mesh__aspect",
    "platens": "loading__platens",
    "backend": "dynamics__response_backend",
    "near_fields": "dynamics__near_field_construction",
}


def parameters_from_arguments(arguments: argparse.Namespace):
    """RunParameters from ``--preset``/``--config`` plus the explicit overrides."""
    from mcepm.sim.parameters import load_toml, preset

    if arguments.config is not None and arguments.preset is not None:
        raise ValueError("give either --config or --preset, not both")
    geometry = getattr(arguments, "geometry", None)
    changes = {
        key: getattr(arguments, name, None)
        for name, key in _OVERRIDES.items()
        if getattr(arguments, name, None) is not None
    }
    if arguments.seed is not None:
        changes["seed"] = arguments.seed
    if arguments.config is None:  # a preset: sizes per geometry, length in eps_y of the changes
        return preset(arguments.preset or "quick", geometry, **changes)
    base = load_toml(arguments.config)
    if geometry is not None and geometry != base.mesh.geometry:
        base = base.replace(mesh__geometry=geometry)
    return base.replace(**changes)


def run_command(arguments: argparse.Namespace) -> int:
    """Run the simulation with a tqdm bar showing strain (in units of the nominal eps_y) and
    events."""
    from mcepm.sim.progress import StrainProgress
    from mcepm.sim.simulation import check_run_output, run_simulation

    check_run_output(arguments.out, name="--out")  # the option's name, not the API's
    parameters = parameters_from_arguments(arguments)
    progress = StrainProgress(parameters, disable=arguments.quiet)
    try:
        out = run_simulation(parameters, arguments.out, resume=arguments.resume, progress=progress)
    finally:
        progress.close()
    print(out)
    return 0


def export_command(arguments: argparse.Namespace) -> int:
    """Write one snapshot (or the final state) as VTK/XDMF, or the event starts as XYZ frames."""
    import numpy as np

    from mcepm.sim.export import (
        VTK_SUFFIXES,
        active_site_frames,
        export_metadata,
        snapshot_fields,
        write_extxyz,
        write_mesh_fields,
    )
    from mcepm.sim.parameters import yield_strain_multiple
    from mcepm.sim.run_file import read_run

    run = read_run(arguments.run_file)
    suffix = arguments.out.suffix
    if suffix == ".xyz":
        width = (
            arguments.strain_bin
            if arguments.strain_bin is not None
            else yield_strain_multiple(run.parameters, 0.05)
        )
        if not width > 0:
            raise ValueError(f"--strain-bin must be > 0, got {width!r}")
        strain_max = run.parameters.loading.strain_max
        frames = int(np.ceil(strain_max / width)) if np.isfinite(width) else 1
        if frames > MAX_XYZ_FRAMES:
            raise ValueError(
                f"--strain-bin {width:g} gives {frames} frames over the run's strain range "
                f"[0, {strain_max:g}]; at most {MAX_XYZ_FRAMES} are written (take "
                f"--strain-bin >= {strain_max / MAX_XYZ_FRAMES:.3g})"
            )
        bins = np.arange(0.0, strain_max + width, width)
        write_extxyz(
            arguments.out,
            active_site_frames(run, strain_bins=bins),
            box=(run.mesh["lx"], run.mesh["ly"]),
            metadata=export_metadata(run),
        )
    elif suffix in VTK_SUFFIXES:
        if arguments.snapshot == -1:
            snapshot = {"strain": run.state.strain, **run.state.as_dict()}
        elif 0 <= arguments.snapshot < len(run.snapshots):
            snapshot = run.snapshots[arguments.snapshot]
        elif not run.snapshots:
            raise ValueError(
                f"--snapshot: {arguments.run_file} has no snapshots; use -1 (the final state), "
                f"got {arguments.snapshot}"
            )
        else:
            raise ValueError(
                f"--snapshot must be -1 (final state) or in [0, {len(run.snapshots)}), "
                f"got {arguments.snapshot}"
            )
        write_mesh_fields(arguments.out, run.mesh, snapshot_fields(snapshot))
    else:
        raise ValueError(
            f"--out must end in .xyz or one of {VTK_SUFFIXES}, got {arguments.out.name!r}"
        )
    print(arguments.out)
    return 0
