"""The one registry of run presets, with overrides by bare field name.

:func:`preset` is :func:`mcepm.sim.parameters.preset` (sizes in
:data:`~mcepm.sim.parameters.PRESET_SIZES`, lengths in nominal yield strains) with friendlier
keywords: every parameter field name is unique across the sections of
:class:`~mcepm.sim.parameters.RunParameters`, so ``n=48`` means ``mesh__n=48`` and
``phi_deg=30`` means ``material__phi_deg=30`` (the ``section__name`` spelling is accepted too).
Angles are in degrees at this edge (``phi_deg``, ``beta_deg``), as in the TOML files and the CLI.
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


def preset(name: str = "quick", geometry: str = "periodic", **overrides) -> RunParameters:
    """Parameters of preset ``name`` (``"quick"`` or ``"paper"``) for ``geometry`` (``"periodic"``
    or ``"biaxial"``), with ``overrides`` by bare field name (``n=48``, ``pressure=4``,
    ``phi_deg=30``, ``seed=3``) or ``section__name``. The run length follows the overrides in
    nominal yield strains unless ``strain_max`` is given (:func:`mcepm.sim.parameters.preset`).

    Raises ValueError naming an unknown preset, geometry or parameter (with the allowed names),
    and whatever a parameter's own validation says about its value.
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
