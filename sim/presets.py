"""The registry of named presets: each name defined once, read by every command that takes one.

A preset is a size of the toolkit's work. Each name is one :class:`Preset` in :data:`PRESETS`,
which holds what the name means to each of its readers:

=================  ==================================================  ======================
name               size                                                readers
=================  ==================================================  ======================
``quick``          minutes on two cores: n = 32 (biaxial sample 24)    runs, suite, figures
``paper``          the paper's n = 80: hours                           runs, suite, figures
``tiny``           seconds, for the tests: n = 10 (biaxial sample 12)  suite, figures
``biaxial_quick``  the biaxial sample of ``quick`` alone: minutes      runs, suite
``biaxial_paper``  the biaxial sample of ``paper`` alone: hours        runs, suite
=================  ==================================================  ======================

The ``biaxial_*`` presets are the experiment's geometry (a plane-strain biaxial test) by itself:
their runs are the biaxial sample of the preset of the same suffix, their suite plan is that
preset's, with the biaxial row families as its default selection (the same runs as the biaxial
rows of ``mcepm validate --preset quick``, hence shared through the run cache). Every biaxial
sample is prepared with the stress spread :data:`BIAXIAL_STRESS_SPREAD`.

* ``runs`` (:class:`RunSizes`) -- the run presets: ``mesh.n`` and the run length of each geometry,
  read by :func:`mcepm.sim.parameters.preset` (hence :func:`mcepm.preset`, ``mcepm run --preset``
  and a sweep spec's ``preset``); a geometry a preset has no size for is refused by name;
* ``suite`` -- the acceptance suite's plan, the fields of
  :class:`mcepm.validation.suite.plan.SuitePreset` (less ``name``), read by
  :func:`mcepm.validation.suite.validate.suite_preset` (:func:`mcepm.validate`,
  ``mcepm validate --preset``, which offers the run presets' names only) and by the figures of the
  same name (Figs. 5, 7, 8 and 9 use its plan);
* ``figures`` -- the paper figures' sample set, the fields of
  :class:`mcepm.paper_figs.data.SampleSet` (less ``name``), read by ``mcepm figures --preset``.

A reader offers the names whose preset has its part (:func:`preset_names`); :func:`get_preset`
answers any other name with one error naming the parameter and the names that reader allows.
Lengths are in units of the nominal yield strain of the run's own geometry
(:func:`mcepm.sim.parameters.yield_strain_multiple`). The parts are plain values: this module
imports nothing of the package, and each reader builds its own frozen dataclass from its part when
its module is imported (:data:`mcepm.validation.suite.plan.PRESETS`,
:data:`mcepm.paper_figs.data.SAMPLE_SETS`), which checks the values.
"""

from __future__ import annotations

import numbers
import re
import types
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

#: The readers of a preset name: the attribute of :class:`Preset` each one reads.
READERS = ("runs", "suite", "figures")


@dataclass(frozen=True)
class RunSize:
    """A run preset in one geometry: ``mesh.n``, ``loading.strain_max`` in nominal yield
    strains of that geometry, and ``preparation.stress_spread`` (None: the parameter's default)."""

    n: int
    strain: float
    stress_spread: float | None = None

    def __post_init__(self):
        if self.stress_spread is not None and (
            isinstance(self.stress_spread, bool)
            or not isinstance(self.stress_spread, numbers.Real)
            or not self.stress_spread >= 0
        ):
            raise ValueError(
                f"stress_spread must be None or a real number >= 0, got {self.stress_spread!r}"
            )
        if isinstance(self.n, bool) or not isinstance(self.n, int) or self.n < 2:
            raise ValueError(f"n must be an integer >= 2, got {self.n!r}")
        if (
            isinstance(self.strain, bool)
            or not isinstance(self.strain, numbers.Real)
            or not self.strain > 0
        ):
            raise ValueError(f"strain must be a real number > 0, got {self.strain!r}")


@dataclass(frozen=True)
class RunSizes:
    """A run preset's size in each geometry (the names of
    :data:`mcepm.sim.parameters.GEOMETRIES`); None where the preset has no run of that geometry
    (at least one has)."""

    periodic: RunSize | None
    biaxial: RunSize | None

    def __post_init__(self):
        for geometry in ("periodic", "biaxial"):
            value = getattr(self, geometry)
            if value is not None and not isinstance(value, RunSize):
                raise ValueError(f"{geometry} must be a RunSize or None, got {value!r}")
        if self.periodic is None and self.biaxial is None:
            raise ValueError("a RunSizes needs a size for at least one geometry")

    @property
    def geometries(self) -> tuple[str, ...]:
        """The geometries with a size, the default (first) one first."""
        return tuple(g for g in ("periodic", "biaxial") if getattr(self, g) is not None)


def _frozen_part(owner: str, reader: str, value) -> Mapping[str, Any] | None:
    """``value`` (a mapping of field names) as a read-only mapping, or None."""
    if value is None:
        return None
    if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
        raise ValueError(
            f"preset {owner!r}: {reader} must be a mapping of field names, got {value!r}"
        )
    return types.MappingProxyType(dict(value))


@dataclass(frozen=True)
class Preset:
    """One named preset: what its name means to each reader (see the module docstring).

    ``runs``, ``suite`` and ``figures`` are None where that reader does not offer the name;
    ``suite`` and ``figures`` are the keyword arguments of the reader's dataclass besides ``name``
    (read-only mappings)."""

    name: str
    summary: str
    runs: RunSizes | None = None
    suite: Mapping[str, Any] | None = field(default=None, hash=False)
    figures: Mapping[str, Any] | None = field(default=None, hash=False)

    def __post_init__(self):
        if not isinstance(self.name, str) or not re.fullmatch(r"[a-z][a-z0-9_]*", self.name):
            raise ValueError(f"name must be an ASCII snake_case word, got {self.name!r}")
        if not isinstance(self.summary, str) or not self.summary:
            raise ValueError(f"preset {self.name!r}: summary must be a non-empty string")
        if self.runs is not None and not isinstance(self.runs, RunSizes):
            raise ValueError(f"preset {self.name!r}: runs must be RunSizes, got {self.runs!r}")
        for reader in ("suite", "figures"):
            object.__setattr__(self, reader, _frozen_part(self.name, reader, getattr(self, reader)))
        if all(getattr(self, reader) is None for reader in READERS):
            raise ValueError(f"preset {self.name!r} has no reader")


# ---- the presets --------------------------------------------------------------------------------
#: ``preparation.stress_spread`` of every biaxial sample (units of the mean cohesion): the setting
#: that the pre-registered scan ``studies/biaxial_prepeak_disorder/plan.md`` picked from the
#: pre-peak activity alone (the smallest spread whose 4 runs at N = 48 hold >= 2 400 pre-peak event
#: pairs; the default 1.0 gives 60: the sample fails brittly and no pre-peak map exists). The
#: periodic cell keeps the default 1.0, the paper's runs.
BIAXIAL_STRESS_SPREAD = 2.0

# quick. Runs: n = 32, < 1 min on 2 cores, a peak and softening at p = 8, phi = 65, to 3 eps_y.
# Biaxial (1 x 2 sample, n across the width): n = 24 (2 x 24 x 48 elements, about the periodic
# quick's count) to 1.5 eps_y (the peak is near 0.6 eps_y, a band has formed by 1.2).
_QUICK_N = 32
_QUICK_BIAXIAL = RunSize(24, 1.5, BIAXIAL_STRESS_SPREAD)
# Suite: about 50 runs at n = 32, ~4 min of CPU (2-3 s per pre-peak run, ~7 s per post-peak run on
# one core), i.e. 2-3 min on 2 cores. n = 32 is the smallest mesh whose far-field annulus
# [4h, L/4] still spans a factor 2 in r; four beta values x 2 samples give 8 runs (~3000 events in
# the pre-peak window) per theta_max case, enough for a ~+-2 deg interval at phi = 65; three beta
# values x 2 samples after the peak (beta = 0, 15, 30 deg favour different box directions near
# 58-63 deg); 3 samples per extra pressure for the envelope (the bootstrap needs >= 2). 3 nominal
# eps_y (about 3.5 measured) reaches the band regime the paper shows at 2.5-3.7.
_QUICK_SUITE = {
    "n": _QUICK_N,
    "prepeak_betas": (0.0, 15.0, 30.0, 45.0),
    "prepeak_samples": 2,
    "prepeak_strain_frac": 1.5,
    "postpeak_betas": (0.0, 15.0, 30.0),
    "postpeak_samples": 2,
    "postpeak_strain_frac": 3.0,
    "envelope_samples": 3,
    "n_boot": 400,
    # biaxial: 8 samples per case (N = 24, 8-9 s a phi = 65 run, 3 s a phi = 30 run on one core),
    # so that theta_max's pre-peak window pools the events of 8 runs; the envelope's 2 per pressure
    "biaxial_n": _QUICK_BIAXIAL.n,
    "biaxial_samples": 8,
    "biaxial_stress_spread": BIAXIAL_STRESS_SPREAD,
}
# Figures: 3 samples per pressure, to 4 nominal eps_y; Fig. 5 beta = 0, 15, 30 x 2.
_QUICK_FIGURES = {
    "fig3_n": _QUICK_N,
    "fig3_samples": 3,
    "fig3_strain": 4.0,
    "fig6_n": _QUICK_N,
    "fig6_samples": 3,
    "fig6_pressures": (4.0, 8.0, 12.0, 16.0),
    "fig6_strain": 4.0,
    "fig2_n": _QUICK_N,
    "fig2_strain": 4.0,
    "fig5_betas": (0.0, 15.0, 30.0),
    "fig5_samples": 2,
}

# paper. Runs: the paper's n = 80, to 4 eps_y; biaxial n = 64 to 2 eps_y.
_PAPER_N = 80
# Suite: n = 80 and 16 samples per pressure, to 4 eps_y; hours of CPU. Biaxial: n = 80 across
# the 1 x 2 sample's width (h = L/80 as in the paper's cell), 8 samples -- deliberately not the
# run preset's biaxial n = 64 (an exact single run that keeps every response column in memory):
# the suite's n = 80 is the size the biaxial acceptance rows and the pre-registered biaxial study
# fix, run with the near_field backend.
_PAPER_SUITE = {
    "n": _PAPER_N,
    "prepeak_betas": (0.0, 15.0, 30.0, 45.0),
    "prepeak_samples": 4,
    "prepeak_strain_frac": 1.5,
    "postpeak_betas": (0.0, 10.0, 20.0, 30.0),
    "postpeak_samples": 4,
    "postpeak_strain_frac": 4.0,
    "envelope_samples": 16,
    "n_boot": 1000,
    "biaxial_n": 80,
    "biaxial_samples": 8,
    "biaxial_envelope_samples": 4,
    "biaxial_stress_spread": BIAXIAL_STRESS_SPREAD,
}
_PAPER_BIAXIAL = RunSize(64, 2.0, BIAXIAL_STRESS_SPREAD)
# Figures: n = 80, the paper's 16 samples per pressure (Fig. 3: 3); Fig. 5 beta = 0, 10, 20, 30
# x 4; the Fig. 2 run at the quick size (the paper's Fig. 2 is a sketch of one element's history).
_PAPER_FIGURES = {
    **_QUICK_FIGURES,
    "fig3_n": _PAPER_N,
    "fig6_n": _PAPER_N,
    "fig6_samples": 16,
    "fig5_betas": (0.0, 10.0, 20.0, 30.0),
    "fig5_samples": 4,
}

# tiny: the figures' test size (no run preset). Suite: the quick plan cut down to n = 10, one
# loading angle and one sample, short post-peak runs, 20 bootstrap draws; biaxial n = 12, 2
# samples to 1 eps_y. Figures: one sample, two pressures, short runs.
_TINY_N = 10
_TINY_SUITE = {
    **_QUICK_SUITE,
    "n": _TINY_N,
    "prepeak_betas": (0.0,),
    "prepeak_samples": 1,
    "postpeak_betas": (0.0,),
    "postpeak_samples": 1,
    "postpeak_strain_frac": 2.0,
    "n_boot": 20,
    "biaxial_n": 12,
    "biaxial_samples": 2,
    "biaxial_envelope_samples": 2,
    "biaxial_strain_frac": 1.0,
}
_TINY_FIGURES = {
    "fig3_n": _TINY_N,
    "fig3_samples": 1,
    "fig3_strain": 1.5,
    "fig6_n": _TINY_N,
    "fig6_samples": 1,
    "fig6_pressures": (4.0, 8.0),
    "fig6_strain": 2.0,
    "fig2_n": _TINY_N,
    "fig2_strain": 1.5,
    "fig5_betas": (0.0, 30.0),
    "fig5_samples": 1,
}

#: Every named preset, in the order the readers list them.
PRESETS: Mapping[str, Preset] = types.MappingProxyType(
    {
        preset.name: preset
        for preset in (
            Preset(
                "quick",
                "minutes on two cores: n = 32 (biaxial sample n = 24)",
                runs=RunSizes(RunSize(_QUICK_N, 3.0), _QUICK_BIAXIAL),
                suite=_QUICK_SUITE,
                figures=_QUICK_FIGURES,
            ),
            Preset(
                "paper",
                "the paper's n = 80: hours",
                runs=RunSizes(RunSize(_PAPER_N, 4.0), _PAPER_BIAXIAL),
                suite=_PAPER_SUITE,
                figures=_PAPER_FIGURES,
            ),
            Preset(
                "tiny",
                "seconds, for the tests: n = 10 (biaxial sample n = 12)",
                suite=_TINY_SUITE,
                figures=_TINY_FIGURES,
            ),
            Preset(
                "biaxial_quick",
                "the biaxial sample of quick alone: minutes (N = 24)",
                runs=RunSizes(None, _QUICK_BIAXIAL),
                suite={**_QUICK_SUITE, "families": ("biaxial",)},
            ),
            Preset(
                "biaxial_paper",
                "the biaxial sample of paper alone: hours (N = 80, run preset 64)",
                runs=RunSizes(None, _PAPER_BIAXIAL),
                suite={**_PAPER_SUITE, "families": ("biaxial",)},
            ),
        )
    }
)


def _check_reader(reader: str) -> None:
    if reader not in READERS:
        raise ValueError(f"reader must be one of {READERS}, got {reader!r}")


def preset_names(reader: str) -> tuple[str, ...]:
    """The names ``reader`` (one of :data:`READERS`) offers: those whose preset has its part."""
    _check_reader(reader)
    return tuple(name for name, preset in PRESETS.items() if getattr(preset, reader) is not None)


def get_preset(name: str, reader: str) -> Preset:
    """The :class:`Preset` called ``name``, offered by ``reader``; otherwise ValueError
    ``preset must be one of (...), got ...`` naming the names that reader allows."""
    names = preset_names(reader)
    if not isinstance(name, str) or name not in names:
        raise ValueError(f"preset must be one of {names}, got {name!r}")
    return PRESETS[name]


__all__ = [
    "BIAXIAL_STRESS_SPREAD",
    "PRESETS",
    "READERS",
    "Preset",
    "RunSize",
    "RunSizes",
    "get_preset",
    "preset_names",
]
