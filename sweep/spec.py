"""The sweep spec: which runs a sweep makes, read from TOML and validated before anything runs.

A spec file (all keys optional)::

    name = "phi-pressure"        # a label, stored in the index
    out = "phi-pressure.sweep"   # output folder, relative to the spec file (CLI --out overrides)
    preset = "quick"             # base parameters: a run preset, "quick" | "paper" |
                                 # "biaxial_quick" | "biaxial_paper"
                                 # (mcepm.sim.parameters.preset; the registry mcepm.sim.presets);
                                 # mesh.geometry in [base], [grid] or [[list]] picks the
                                 # preset's run of that geometry (size, length, preparation)
    # config = "base.toml"       # ... or a run TOML as for `mcepm run --config` (not both)
    strain_unit = "eps_y"        # "absolute" (default) | "eps_y": loading.strain_max and
                                 # output.snapshot_strains in units of each run's nominal eps_y
                                 # (of its geometry: periodic cell or biaxial sample)
    seeds = [0, 1, 2]            # or { start = 0, count = 16 }; default: the base seed

    [base]                       # fixed overrides of the base, same tables as a run TOML
    mesh.n = 16

    [grid]                       # every combination of these values (Cartesian product)
    material.phi_deg = [30.0, 65.0]
    loading.pressure = [4.0, 8.0]

    [[list]]                     # explicit points; each is combined with every grid point
    material.dilatancy = 0.0
    [[list]]
    material.dilatancy = 0.2
    loading.beta_deg = 10.0

Parameters are named ``section.name`` as in :mod:`mcepm.sim.parameters` (``mesh``, ``material``,
``loading``, ``dynamics``, ``preparation``, ``output``); seeds come only from ``seeds``. Runs are
ordered list point (outer), grid point (in the order the keys are written, last key fastest), seed
(inner). Every run is built and validated when the spec is made: a bad value raises
:class:`SpecError` naming the parameter, the allowed range and the point it belongs to.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcepm.common.input_files import read_toml
from mcepm.sim.parameters import (
    PRESET_NAMES,
    RunParameters,
    load_toml,
    preset,
    yield_strain_multiple,
)
from mcepm.sim.presets import get_preset

STRAIN_UNITS = ("absolute", "eps_y")
#: The names ``preset`` takes: the run presets (:data:`mcepm.sim.parameters.PRESET_NAMES`).
PRESETS = PRESET_NAMES
_TOP_LEVEL = ("name", "out", "preset", "config", "strain_unit", "seeds", "base", "grid", "list")
_SECTIONS = tuple(f.name for f in dataclasses.fields(RunParameters) if f.name != "seed")


class SpecError(ValueError):
    """An invalid sweep spec; the message names the offending key and what is allowed."""


def _section_fields(section: str) -> list[str]:
    kind = type(getattr(RunParameters(), section))
    return [f.name for f in dataclasses.fields(kind)]


def check_parameter_name(where: str, name: str) -> str:
    """``section.name`` of a run parameter, or SpecError listing the allowed names."""
    if name == "seed":
        raise SpecError(
            f"{where}: 'seed' cannot be set here; give the seeds as the top-level "
            "'seeds' (a list, or {start = S, count = N})"
        )
    section, _, key = name.partition(".")
    if section not in _SECTIONS or not key or "." in key:
        raise SpecError(
            f"{where}: unknown parameter {name!r}; parameters are 'section.name' with "
            f"section one of {sorted(_SECTIONS)}"
        )
    allowed = _section_fields(section)
    if key not in allowed:
        raise SpecError(f"{where}: unknown parameter {name!r}; allowed in [{section}]: {allowed}")
    return name


def _flatten(where: str, table: Any) -> dict[str, Any]:
    """``{"material": {"phi_deg": 30}}`` or ``{"material.phi_deg": 30}`` ->
    ``{"material.phi_deg": 30}``."""
    if not isinstance(table, dict):
        raise SpecError(f"{where} must be a table of 'section.name = value', got {table!r}")
    flat = {}
    for key, value in table.items():
        if isinstance(value, dict):
            for inner, inner_value in value.items():
                if isinstance(inner_value, dict):
                    raise SpecError(
                        f"{where}: {key}.{inner} is nested too deeply; parameters are "
                        "'section.name'"
                    )
                flat[check_parameter_name(where, f"{key}.{inner}")] = inner_value
        else:
            flat[check_parameter_name(where, key)] = value
    return flat


def _freeze(value):
    """TOML arrays -> tuples (the tuple-valued parameters and hashable labels)."""
    return tuple(_freeze(v) for v in value) if isinstance(value, list) else value


def _changes(assignments: dict[str, Any]) -> dict[str, Any]:
    return {name.replace(".", "__"): value for name, value in assignments.items()}


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its full parameters and the values that vary across the sweep
    (``{"section.name": value, ..., "seed": seed}``, the grid/list keys in spec order)."""

    parameters: RunParameters
    varied: dict


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep; :meth:`runs` lists its runs (see the module docstring for the order).

    ``grid``: ``(("section.name", (v1, v2, ...)), ...)``; ``points``:
    ``(({"section.name": v}), ...)`` as tuples of ``(name, value)`` pairs; ``seeds``: distinct
    integers >= 0 (empty: the base seed).
    ``strain_unit = "eps_y"`` multiplies ``loading.strain_max`` and ``output.snapshot_strains`` of
    every run by its nominal yield strain in its own geometry (the periodic cell's shear strain or
    the biaxial sample's axial shortening: :func:`mcepm.sim.parameters.yield_strain_multiple`).
    ``geometry_bases``: ``(("biaxial", RunParameters), ...)``, the base of the runs whose grid or
    list point sets ``mesh.geometry`` to that geometry (a preset's run of each of its geometries,
    with ``[base]`` applied: its size, length and preparation are per geometry); other runs
    start from ``base``.
    """

    base: RunParameters = field(default_factory=RunParameters)
    geometry_bases: tuple = ()
    grid: tuple = ()
    points: tuple = ()
    seeds: tuple = ()
    strain_unit: str = "absolute"
    name: str = ""
    out: Path | None = None

    def __post_init__(self):
        if not isinstance(self.base, RunParameters):
            raise SpecError(f"base must be a RunParameters, got {self.base!r}")
        if self.strain_unit not in STRAIN_UNITS:
            raise SpecError(f"strain_unit must be one of {STRAIN_UNITS}, got {self.strain_unit!r}")
        if not isinstance(self.name, str):
            raise SpecError(f"name must be a string, got {self.name!r}")
        grid = []
        for name, values in self.grid:
            check_parameter_name("grid", name)
            if not isinstance(values, (list, tuple)) or len(values) == 0:
                raise SpecError(f"grid: {name} must be a non-empty list of values, got {values!r}")
            grid.append((name, tuple(_freeze(v) for v in values)))
        names = [name for name, _ in grid]
        if len(set(names)) != len(names):
            raise SpecError(f"grid: a parameter is given twice in {names}")
        object.__setattr__(self, "grid", tuple(grid))
        points = []
        for i, point in enumerate(self.points):
            pairs = tuple(point.items()) if isinstance(point, dict) else tuple(point)
            for name, _ in pairs:
                check_parameter_name(f"list[{i}]", name)
                if name in names:
                    raise SpecError(
                        f"list[{i}]: {name} is also a grid parameter; give it in one "
                        "of [grid] or [[list]]"
                    )
            points.append(tuple((name, _freeze(value)) for name, value in pairs))
        object.__setattr__(self, "points", tuple(points))
        seeds = tuple(self.seeds)
        for seed in seeds:
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise SpecError(f"seeds must be integers >= 0, got {seed!r}")
        if len(set(seeds)) != len(seeds):
            raise SpecError(f"seeds must be distinct, got {list(seeds)}")
        object.__setattr__(self, "seeds", seeds)
        object.__setattr__(self, "_runs", tuple(self._build()))

    def _build(self):
        points = self.points or ((),)
        keys = [name for name, _ in self.grid]
        seeds = self.seeds or (self.base.seed,)
        for point in points:
            for combination in itertools.product(*(values for _, values in self.grid)):
                assignments = dict(point) | dict(zip(keys, combination, strict=True))
                for seed in seeds:
                    varied = {**assignments, "seed": seed}
                    yield SweepRun(self._parameters(assignments, seed, varied), varied)

    def _parameters(self, assignments: dict, seed: int, varied: dict) -> RunParameters:
        label = ", ".join(f"{k}={v!r}" for k, v in varied.items())
        try:
            base = dict(self.geometry_bases).get(assignments.get("mesh.geometry"), self.base)
            parameters = base.replace(**_changes(assignments), seed=seed)
            if self.strain_unit == "eps_y":  # the unit of each run's own geometry
                parameters = parameters.replace(
                    loading__strain_max=yield_strain_multiple(
                        parameters, parameters.loading.strain_max
                    ),
                    output__snapshot_strains=tuple(
                        yield_strain_multiple(parameters, s)
                        for s in parameters.output.snapshot_strains
                    ),
                )
        except (ValueError, TypeError) as error:
            raise SpecError(f"run {{{label}}}: {error}") from None
        return parameters

    def runs(self) -> list[SweepRun]:
        """Every run of the sweep, in order (``len = max(1, len(points)) * prod(len(grid values))
        * max(1, len(seeds))``)."""
        return list(self._runs)

    def to_dict(self) -> dict:
        """A JSON-able description (stored as the index's provenance)."""
        return {
            "name": self.name,
            "base": self.base.to_dict(),
            "strain_unit": self.strain_unit,
            "grid": {name: list(values) for name, values in self.grid},
            "list": [dict(point) for point in self.points],
            "seeds": list(self.seeds),
            "runs": len(self._runs),
        }


def _seeds(value) -> tuple:
    if isinstance(value, dict):
        extra = set(value) - {"start", "count"}
        start, count = value.get("start", 0), value.get("count")
        if (
            extra
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in (start, count))
            or start < 0
            or count < 1
        ):
            raise SpecError(
                f"seeds must be a list of integers >= 0 or {{start = S >= 0, count = N "
                f">= 1}}, got {value!r}"
            )
        return tuple(range(start, start + count))
    if isinstance(value, list):
        return tuple(value)
    raise SpecError(
        f"seeds must be a list of integers >= 0 or {{start = S, count = N}}, got {value!r}"
    )


def spec_from_dict(data: dict, folder: str | Path = ".") -> SweepSpec:
    """A :class:`SweepSpec` from the parsed TOML ``data``; relative paths are relative to
    ``folder``."""
    folder = Path(folder)
    unknown = sorted(set(data) - set(_TOP_LEVEL))
    if unknown:
        raise SpecError(f"unknown top-level keys {unknown}; allowed: {list(_TOP_LEVEL)}")
    if "preset" in data and "config" in data:
        raise SpecError("give either preset or config, not both")
    overrides = _flatten("[base]", data.get("base", {}))
    presets: dict = {}  # a preset's run of each of its geometries
    if "preset" in data:
        # a run preset of the registry (mcepm.sim.presets): its size, length and preparation are
        # those of a geometry, so mesh.geometry ([base], [grid] or [[list]]) picks the preset's
        # run of that geometry instead of being set on top of another geometry's
        geometry = overrides.pop("mesh.geometry", None)
        try:
            base = preset(data["preset"], geometry)
            geometries = get_preset(data["preset"], "runs").runs.geometries
            presets = {g: preset(data["preset"], g) for g in geometries}
        except ValueError as error:  # the registry's message: the allowed names
            raise SpecError(str(error)) from None
    elif "config" in data:
        config = folder / str(data["config"])
        if not config.is_file():
            raise SpecError(f"config: no such run TOML file {str(config)!r}")
        try:
            base = load_toml(config)
        except ValueError as error:  # name the file once (load_toml's own messages do)
            message = str(error)
            raise SpecError(
                message if str(config) in message else f"config {str(config)!r}: {message}"
            ) from None
    else:
        base = RunParameters()
    try:
        changes = _changes({k: _freeze(v) for k, v in overrides.items()})
        base = base.replace(**changes)
        geometry_bases = tuple((g, run.replace(**changes)) for g, run in presets.items())
    except (ValueError, TypeError) as error:
        raise SpecError(f"[base]: {error}") from None
    grid = _flatten("[grid]", data.get("grid", {}))
    for name, values in grid.items():
        if not isinstance(values, list):
            raise SpecError(f"[grid]: {name} must be a list of values, got {values!r}")
    points = data.get("list", [])
    if not isinstance(points, list) or not all(isinstance(p, dict) for p in points):
        raise SpecError(
            "list must be an array of tables: [[list]] blocks of 'section.name = value'"
        )
    points = [_flatten(f"[[list]] #{i + 1}", p) for i, p in enumerate(points)]
    set_anywhere = set(overrides) | set(grid) | {name for point in points for name in point}
    if data.get("strain_unit") == "eps_y" and "loading.strain_max" not in set_anywhere:
        # the base's strain_max is absolute (a preset's or a config's): scaling it by eps_y would
        # silently run ~eps_y times longer than meant
        raise SpecError(
            'strain_unit = "eps_y" needs loading.strain_max in [base], [grid] or '
            "[[list]] (in units of eps_y); the base parameters' value is absolute"
        )
    out = data.get("out")
    if out is not None and not isinstance(out, str):
        raise SpecError(f"out must be a folder name (string), got {out!r}")
    return SweepSpec(
        base=base,
        geometry_bases=geometry_bases,
        grid=tuple(grid.items()),
        points=tuple(points),
        seeds=_seeds(data["seeds"]) if "seeds" in data else (),
        strain_unit=data.get("strain_unit", "absolute"),
        name=data.get("name", ""),
        out=None if out is None else folder / out,
    )


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec TOML file (see the module docstring)."""
    path = Path(path)
    try:
        data = read_toml(path, what="sweep spec")
    except ValueError as error:  # missing, a folder, unreadable, not UTF-8 or not TOML
        raise SpecError(str(error)) from None
    try:
        return spec_from_dict(data, path.parent)
    except SpecError as error:
        raise SpecError(f"{path}: {error}") from None
