"""The run presets of the notebook API, with overrides by bare field name.

The presets themselves are the registry :mod:`mcepm.sim.presets` (one definition of each name,
read as well by the acceptance suite, the figures and sweep specs); :func:`preset` is
:func:`mcepm.sim.parameters.preset` (sizes from the registry, lengths in nominal yield strains of
the run's geometry) with friendlier keywords: every parameter field name is unique across the
sections of :class:`~mcepm.sim.parameters.RunParameters`, so ``n=48`` means ``mesh__n=48`` and
``phi_deg=30`` means ``material__phi_deg=30`` (the ``section__name`` spelling is accepted too).
Angles are in degrees at this edge (``phi_deg``, ``beta_deg``), as in the TOML files and the CLI.
:data:`PRESET_NAMES` are the names it takes (``mcepm run --preset`` takes the same).
"""

from __future__ import annotations

import dataclasses

from mcepm.sim.parameters import PRESET_NAMES, SECTION_NAMES, RunParameters
from mcepm.sim.parameters import preset as _sim_preset


def _field_sections() -> dict[str, str]:
    """``field name -> section`` of every parameter field (names are unique across sections)."""
    defaults = RunParameters()
    sections = {}
    for section in SECTION_NAMES:
        for field in dataclasses.fields(getattr(defaults, section)):
            if field.name in sections:  # would make a bare name ambiguous: keep the registry honest
                raise RuntimeError(f"parameter name {field.name!r} is in two sections")
            sections[field.name] = section
    return sections


def preset(name: str = "quick", geometry: str | None = None, **overrides) -> RunParameters:
    """The parameters of a named run preset, with overrides by bare field name.

    Parameters
    ----------
    name : str, default "quick"
        A run preset of the registry :mod:`mcepm.sim.presets`, one of :data:`PRESET_NAMES`:
        ``"quick"`` (n = 32, biaxial n = 24; minutes) or ``"paper"`` (the paper's n = 80,
        biaxial n = 64; hours), or the experiment's geometry alone: ``"biaxial_quick"``,
        ``"biaxial_paper"`` (the same biaxial runs).
    geometry : str, optional
        ``"periodic"`` (the periodic cell under axial shear) or ``"biaxial"`` (the biaxial test's
        sample between platens, prepared with the stress spread
        :data:`mcepm.sim.presets.BIAXIAL_STRESS_SPREAD`); each has its own size and run length.
        Default: the preset's own, ``"periodic"`` except for the ``biaxial_*`` presets.
    **overrides
        Parameter values by bare field name (``n=48``, ``pressure=4``, ``phi_deg=30``,
        ``seed=3``) or as ``section__name`` (``mesh__n=48``), applied before the run length is
        set. The length follows them: it is the preset's number of nominal yield strains of the
        changed parameters in ``geometry``
        (:func:`mcepm.sim.parameters.yield_strain_multiple`), unless ``strain_max`` is given,
        which is then the absolute length.

    Returns
    -------
    RunParameters
        Validated parameters, the same as :func:`mcepm.sim.parameters.preset` gives for the
        ``section__name`` spelling of the overrides (hence the same runs as
        ``mcepm run --preset``).

    Raises
    ------
    ValueError
        An unknown preset (``preset must be one of ('quick', 'paper', ...), got ...``), geometry
        (also one the preset has no size for) or parameter name, each naming the allowed values;
        or a value out of its parameter's range (named with the range).
    """
    sections = _field_sections()
    changes = {}
    for key, value in overrides.items():
        if key == "seed" or "__" in key:
            changes[key] = value
        elif key in sections:
            changes[f"{sections[key]}__{key}"] = value
        else:
            raise ValueError(
                f"unknown parameter {key!r}; allowed: seed, " + ", ".join(sorted(sections))
            )
    return _sim_preset(name, geometry, **changes)


__all__ = ["PRESET_NAMES", "preset"]
