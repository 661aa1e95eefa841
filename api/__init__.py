"""mcepm: Mohr-Coulomb elasto-plastic model of a granular solid, its theory and its validation.

The notebook entry points (everything else is in the sub-packages ``mcepm.theory``, ``mcepm.sim``,
``mcepm.validation``, ``mcepm.paper_figs``, ``mcepm.sweep``)::

    import mcepm
    parameters = mcepm.preset("quick", n=24, phi_deg=30)   # RunParameters, validated
    run = mcepm.run(parameters)                              # in memory (or out="run.h5")
    run.stress_strain["sigma"], run.events["event_element"], run.snapshot(0.01)["stress"]
    again = mcepm.load("run.h5")                             # a run file, as a Run
    analysis = mcepm.analyse([run, again])                   # theta_max, theta_sh, envelope
    analysis.cases[0].theta_sh.measured, print(analysis.table())

* :func:`preset` -- a run preset of the one preset registry (:mod:`mcepm.sim.presets`, which the
  suite, the figures and sweep specs read too) with overrides by bare field name;
* :func:`run` -- simulate; the same bits as ``mcepm run`` for the same parameters;
* :func:`load` -- read a run file; :class:`Run` -- what both return;
* :func:`analyse` -- typed measurements of runs
  (:class:`mcepm.validation.suite.analysis.Analysis`);
* :func:`validate` -- the acceptance suite, a :class:`Report` (``.rows``, ``.table()``,
  ``.to_frame()``, ``.exit_status``), as ``mcepm validate``;
* :func:`infer` -- local friction and dilatancy from a measured ``phi_r`` and the angles, by the
  calibration of the measurement's geometry (biaxial by default), as ``mcepm infer``.

Conventions at this edge: angles in degrees (``phi_deg``, ``beta_deg``, the measured theta_max
and theta_sh); stress arrays Voigt ``[s_xx, s_yy, s_xy]`` tension positive, the pressure ``p``
positive in compression; units of the simulation (shear modulus, mean cohesion and box side 1).

Each name is imported from its module on first use (PEP 562): ``import mcepm`` loads neither the
simulation (numba, scikit-fem) nor the validation suite, so neither does ``import mcepm.theory``
or ``import mcepm.common``, which run this file first.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mcepm.common.lazy import lazy_exports

if TYPE_CHECKING:  # the names as type checkers and IDEs see them; imported on first use below
    from mcepm.analyses import analyse
    from mcepm.inference import infer
    from mcepm.presets import PRESET_NAMES, preset
    from mcepm.runs import Run, load, run
    from mcepm.validation.suite.validate import Report, validate

    __version__: str

# ``import mcepm`` imports none of these (PEP 562): the simulation (numba, scikit-fem) and the
# validation suite load on the first use of a name that needs them, so that ``import mcepm.theory``
# or ``import mcepm.common.atomic`` (which run this file first) stay cheap.
_EXPORTS = {
    "analyse": "analyses",
    "infer": "inference",
    "PRESET_NAMES": "presets",
    "preset": "presets",
    "Run": "runs",
    "load": "runs",
    "run": "runs",
    "Report": "validation.suite.validate",
    "validate": "validation.suite.validate",
}
# ``mcepm.<name>`` works for these without importing them first, as it did for most of them when
# this file imported the API eagerly (which bound them as a side effect).
_SUBMODULES = (
    "analyses",
    "cli",
    "common",
    "inference",
    "paper_figs",
    "presets",
    "runs",
    "sim",
    "sweep",
    "theory",
    "validation",
)
_export, _listed = lazy_exports(__name__, _EXPORTS, _SUBMODULES)


def _installed_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("mcepm")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from an uninstalled tree
        return "0+unknown"


def __getattr__(name: str) -> object:
    """The name ``name`` of the API, its module imported on first use (PEP 562); ``__version__``
    read from the installed distribution once."""
    if name == "__version__":
        version = globals()["__version__"] = _installed_version()
        return version
    return _export(name)


def __dir__() -> list[str]:
    return sorted({*_listed(), "__version__"})


__all__ = [
    "PRESET_NAMES",
    "Report",
    "Run",
    "__version__",
    "analyse",
    "infer",
    "load",
    "preset",
    "run",
    "validate",
]
