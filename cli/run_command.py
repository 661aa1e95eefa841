"""``mcepm run``: one simulation to an HDF5 file, with a progress bar and ``--resume``."""
from __future__ import annotations

import argparse
from pathlib import Path


def register(commands) -> None:
    """Add the ``run`` command to the top-level sub-parsers."""
    run = commands.add_parser("run", help="run one simulation of the FEM Mohr-Coulomb model")
    run.add_argument("--config", type=Path, help="TOML file of parameters (see mcepm.sim.parameters)")
    run.add_argument("--preset", choices=("quick", "paper"), default=None,
                     help="base parameters (default: quick unless --config is given)")
    run.add_argument("--pressure", type=float, help="confining pressure p, units of mean cohesion")
    run.add_argument("--phi", type=float, help="local friction angle, degrees [0, 90)")
    run.add_argument("--dilatancy", type=float, help="local dilatancy d (eps_v = 2 d |d eps_p|)")
    run.add_argument("--seed", type=int, help="random seed (mesh, material, preparation)")
    run.add_argument("--n", type=int, help="mesh resolution: h = L/n, about 2 n^2 elements")
    run.add_argument("--beta", type=float, help="loading-axis angle relative to the box, degrees")
    run.add_argument("--protocol", choices=("overdamped", "quasistatic"))
    run.add_argument("--strain-max", type=float, help="final shear strain (absolute)")
    run.add_argument("--out", type=Path, required=True, help="output HDF5 file (.h5)")
    run.add_argument("--resume", action="store_true", help="continue from the checkpoint of --out")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(handler=run_command)


_OVERRIDES = {"pressure": "loading__pressure", "phi": "material__phi_deg",
              "dilatancy": "material__dilatancy", "n": "mesh__n", "beta": "loading__beta_deg",
              "protocol": "dynamics__protocol", "strain_max": "loading__strain_max"}


def parameters_from_arguments(arguments: argparse.Namespace):
    """RunParameters from ``--preset``/``--config`` plus the explicit overrides."""
    from mcepm.sim.parameters import load_toml, preset

    if arguments.config is not None and arguments.preset is not None:
        raise ValueError("give either --config or --preset, not both")
    base = load_toml(arguments.config) if arguments.config is not None else preset(arguments.preset or "quick")
    changes = {key: getattr(arguments, name) for name, key in _OVERRIDES.items()
               if getattr(arguments, name) is not None}
    if arguments.seed is not None:
        changes["seed"] = arguments.seed
    return base.replace(**changes)


def run_command(arguments: argparse.Namespace) -> int:
    """Run the simulation with a tqdm bar showing strain (in units of the nominal eps_y) and events."""
    from tqdm import tqdm

    from mcepm.sim.parameters import nominal_yield_strain
    from mcepm.sim.runner import run_simulation

    parameters = parameters_from_arguments(arguments)
    eps_y = nominal_yield_strain(parameters.material, parameters.loading)
    total = parameters.loading.strain_max / eps_y
    bar = tqdm(total=round(total, 3), unit="eps_y", disable=arguments.quiet,
               bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} eps_y [{elapsed}<{remaining}{postfix}]")

    def progress(state, recorder):
        bar.update(round(state.strain / eps_y, 3) - bar.n)
        bar.set_postfix(avalanches=state.avalanche, substeps=state.substep, refresh=False)

    try:
        out = run_simulation(parameters, arguments.out, resume=arguments.resume, progress=progress)
    finally:
        bar.close()
    print(out)
    return 0
