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
  (:class:`mcepm.validation.observables.analysis.Analysis`);
* :func:`validate` -- the acceptance suite, a :class:`Report` (``.rows``, ``.table()``,
  ``.to_frame()``, ``.exit_status``), as ``mcepm validate``.
"""

from __future__ import annotations

from importlib import metadata as _metadata

from mcepm.analyses import analyse
from mcepm.presets import PRESET_NAMES, preset
from mcepm.runs import Run, load, run
from mcepm.validation.suite.validate import Report, validate

try:
    __version__ = _metadata.version("mcepm")
except _metadata.PackageNotFoundError:  # pragma: no cover - running from an uninstalled tree
    __version__ = "0+unknown"

__all__ = [
    "PRESET_NAMES",
    "Report",
    "Run",
    "__version__",
    "analyse",
    "load",
    "preset",
    "run",
    "validate",
]
