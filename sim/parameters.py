"""Run parameters of the reference simulation: one frozen, validated dataclass per concern.

Units: shear modulus ``mu = 1``, mean cohesion ``cohesion_mean = 1`` and box side ``L = 1`` unless
set; time in units of the plastic relaxation time ``tau_pl``. Stress sign convention of the package:
pressure positive in compression. Angles are degrees in these user-facing records (``*_deg``) and
radians inside the model. Every invalid value raises ``ValueError`` naming the parameter and its
allowed range. :func:`load_toml` reads a file with one table per concern (``[mesh]``,
``[material]``, ``[loading]``, ``[dynamics]``, ``[preparation]``, ``[output]``) plus a top-level
``seed``.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.presets import get_preset, preset_names

PROTOCOLS = ("quasistatic", "overdamped")
#: Stress-response backends (:class:`DynamicsParameters`): the exact model and the three named
#: approximations.
RESPONSE_BACKENDS = ("exact", "near_field", "continuum_far_field", "coarse_far_field")
#: How the near-field backends make their near fields (:class:`DynamicsParameters`): one solve per
#: element when it first yields, or all of them before the run by probing (in the biaxial sample
#: only with the ``coarse_far_field`` backend, whose coarse field is what probing subtracts there).
NEAR_FIELD_CONSTRUCTIONS = ("on_demand", "probing")
GEOMETRIES = ("periodic", "biaxial")
PLATENS = ("frictionless", "rough")
#: H/W of the biaxial sample when ``mesh.aspect`` is not set (Desrues-type samples, design notes).
DEFAULT_ASPECT = 2.0
#: The largest H/W (and 1 / the smallest) of a biaxial sample: a sample 16 times taller than wide
#: is a column whose platens no longer matter, 16 times wider a layer that is all platen; the bound
#: also keeps the element count ``2 n^2 aspect`` a number the memory check can state.
MAX_ASPECT = 16.0
#: Largest ``loading.pressure`` (units of the mean cohesion): past ~1e16 the cohesion is below
#: float64's resolution of the yield stress, and at 1e50 a run failed deep in the stress response
#: with a message that named nothing the user gave; 1e12 keeps four digits of the cohesion.
MAX_PRESSURE = 1e12


def _real(owner: str, name: str, value, low=None, high=None, *, low_open=False, high_open=False):
    label = f"{owner}.{name}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{label} must be a finite real number, got {value!r}")
    value = float(value)
    below = low is not None and (value <= low if low_open else value < low)
    above = high is not None and (value >= high if high_open else value > high)
    if below or above:
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        low_text = "-inf" if low is None else f"{low:g}"
        high_text = "inf" if high is None else f"{high:g}"
        bounds = f"{left}{low_text}, {high_text}{right}"
        raise ValueError(f"{label} must lie in {bounds}, got {value!r}")
    return value


def _integer(owner: str, name: str, value, low: int):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise ValueError(f"{owner}.{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _sequence(owner: str, name: str, value) -> tuple:
    """``value`` as a tuple when it is a sequence of values (a TOML array, a tuple, a 1-d numpy
    array); ValueError for a number, a string or a table."""
    if not isinstance(value, (str, bytes, Mapping)):
        try:
            return tuple(value)
        except TypeError:  # a number, a 0-d array
            pass
    raise ValueError(f"{owner}.{name} must be a list of values, got {value!r}")


def _set(instance, name, value):
    object.__setattr__(instance, name, value)


@dataclass(frozen=True)
class MeshParameters:
    """The sample and its irregular P1 mesh.

    ``geometry = "periodic"`` (default, the paper's): an ``lx x ly`` periodic cell with about
    ``2 n^2`` triangles (``h = sqrt(lx ly)/n``). ``geometry = "biaxial"``: the plane-strain sample
    of a biaxial test (:mod:`mcepm.sim.boundary`), ``W = lx`` wide and ``H = aspect W`` tall
    (``aspect`` default :data:`DEFAULT_ASPECT`), ``n`` cells across ``W`` (``h = W / n``); ``ly`` is
    the periodic cell's and must keep its default there, and ``aspect`` is the biaxial sample's.
    """

    n: int = 80
    lx: float = 1.0
    ly: float = 1.0
    smoothing_sweeps: int = 20
    geometry: str = "periodic"
    aspect: float | None = None

    def __post_init__(self):
        _set(self, "n", _integer("mesh", "n", self.n, 8))
        _set(self, "lx", _real("mesh", "lx", self.lx, 0.0, low_open=True))
        _set(self, "ly", _real("mesh", "ly", self.ly, 0.0, low_open=True))
        _set(
            self, "smoothing_sweeps", _integer("mesh", "smoothing_sweeps", self.smoothing_sweeps, 0)
        )
        if self.geometry not in GEOMETRIES:
            raise ValueError(f"mesh.geometry must be one of {GEOMETRIES}, got {self.geometry!r}")
        if self.aspect is not None:
            _set(
                self,
                "aspect",
                _real("mesh", "aspect", self.aspect, 1.0 / MAX_ASPECT, MAX_ASPECT),
            )
        if self.geometry == "periodic" and self.aspect is not None:
            raise ValueError(
                "mesh.aspect is the biaxial sample's H/W; it needs "
                "mesh.geometry = 'biaxial' (the periodic cell uses mesh.lx, mesh.ly)"
            )
        if self.geometry == "biaxial" and self.ly != 1.0:
            raise ValueError(
                f"mesh.ly is the periodic cell's height; the biaxial sample is "
                f"mesh.lx wide and mesh.aspect x mesh.lx tall (got mesh.ly = "
                f"{self.ly!r})"
            )

    @property
    def height(self) -> float:
        """The sample height: ``ly`` (periodic) or ``aspect lx`` (biaxial)."""
        if self.geometry == "periodic":
            return self.ly
        return (DEFAULT_ASPECT if self.aspect is None else self.aspect) * self.lx


@dataclass(frozen=True)
class MaterialParameters:
    """Elastic moduli and the per-element Mohr-Coulomb material.

    ``cohesion_mean`` is the mean of the exponential cohesion distribution; ``phi_deg`` the local
    friction angle (the same in every element, as in the paper). ``stress_drop`` is ``delta``:
    an event relaxes ``tau_m`` to ``(1 - delta) tau_m(yield)``; each event draws ``delta`` uniformly
    in ``stress_drop +- stress_drop_spread``. ``dilatancy`` ``d`` adds the plastic volumetric strain
    ``eps_v = 2 d |d eps_p|`` to every plastic increment (0 in the paper's simulations).
    """

    mu: float = 1.0
    K: float = 2.0
    cohesion_mean: float = 1.0
    phi_deg: float = 65.0
    stress_drop: float = 0.3
    stress_drop_spread: float = 0.0
    dilatancy: float = 0.0

    def __post_init__(self):
        _set(self, "mu", _real("material", "mu", self.mu, 0.0, low_open=True))
        _set(self, "K", _real("material", "K", self.K, 0.0, low_open=True))
        _set(
            self,
            "cohesion_mean",
            _real("material", "cohesion_mean", self.cohesion_mean, 0.0, low_open=True),
        )
        _set(self, "phi_deg", _real("material", "phi_deg", self.phi_deg, 0.0, 90.0, high_open=True))
        _set(
            self,
            "stress_drop",
            _real(
                "material", "stress_drop", self.stress_drop, 0.0, 1.0, low_open=True, high_open=True
            ),
        )
        spread = _real("material", "stress_drop_spread", self.stress_drop_spread, 0.0)
        if spread >= min(self.stress_drop, 1.0 - self.stress_drop):
            raise ValueError(
                "material.stress_drop_spread must lie in [0, min(stress_drop, 1 - stress_drop)) = "
                f"[0, {min(self.stress_drop, 1.0 - self.stress_drop):g}), got {spread!r}"
            )
        _set(self, "stress_drop_spread", spread)
        _set(self, "dilatancy", _real("material", "dilatancy", self.dilatancy, 0.0, 1.0))

    @property
    def phi(self) -> float:
        """Friction angle in radians."""
        return math.radians(self.phi_deg)


@dataclass(frozen=True)
class LoadingParameters:
    """Confinement and loading.

    Periodic cell: area-preserving axial shear ``E = eps R(beta)(e1 e1 - e2 e2)R(beta)^T``.
    Biaxial sample: ``strain_max`` is the final axial shortening ``eps_a`` of the platens, the
    sides carry the constant confining traction ``-pressure n``; ``platens`` is
    ``"frictionless"`` (default) or ``"rough"`` and is refused for the periodic cell, as is
    ``beta_deg != 0`` for the biaxial sample (its loading axis is the box's y axis).

    ``pressure`` (units of ``cohesion_mean``, ``>= 0``: a confining pressure; ``p = 0`` is an
    unconfined sample whose strength is the cohesion alone, and a negative, pulling, confinement
    is refused, since the model's tension rule is a cut-off for local tension inside a confined
    sample, not a material law for a sample under tension) is set by the imposed volumetric strain
    ``-pressure/(2K) I``; the area stays constant afterwards. ``beta_deg`` rotates the loading axes
    relative to the box (0 = the paper: x extends, y is the most compressive axis). ``strain_max``
    is the final shear strain ``eps`` (absolute; ``eps_y = sigma_y/(2 mu)`` is about 4 with the
    default units, see :func:`nominal_yield_strain`).
    """

    pressure: float = 8.0
    beta_deg: float = 0.0
    strain_max: float = 16.0
    platens: str | None = None

    def __post_init__(self):
        _set(self, "pressure", _real("loading", "pressure", self.pressure, 0.0, MAX_PRESSURE))
        _set(self, "beta_deg", _real("loading", "beta_deg", self.beta_deg, -90.0, 90.0))
        _set(
            self, "strain_max", _real("loading", "strain_max", self.strain_max, 0.0, low_open=True)
        )
        if self.platens is not None and self.platens not in PLATENS:
            raise ValueError(f"loading.platens must be one of {PLATENS}, got {self.platens!r}")

    def platen_mode(self) -> str:
        """The platens of a biaxial sample: ``platens`` or ``"frictionless"`` when not set."""
        return self.platens or "frictionless"

    @property
    def beta(self) -> float:
        """Loading angle in radians."""
        return math.radians(self.beta_deg)


@dataclass(frozen=True)
class DynamicsParameters:
    """Time integration and the numerical accelerators of the model.

    ``protocol``: ``"quasistatic"`` (load exactly to the next yield, relax avalanches at fixed
    strain) or ``"overdamped"`` (strain grows at ``strain_rate`` per ``tau_pl`` while
    elements relax).
    ``dt`` is the synchronous sub-step in units of ``tau_pl`` (at most 1: the explicit relaxation
    of an element shrinks its stress gap by the factor ``1 - k dt``, ``k`` ~ 0.5-0.75 its
    self-response in units of ``2 mu``). Measured (quick preset, 3 seeds): dt = 0.25, 0.5 and 1.0
    give peaks 6.44, 6.45, 6.44 and residual stresses 6.01, 6.00, 6.03 (mean curve difference 0.6%),
    so the quasi-static results do not depend on it; dt = 1 needs 2.3x fewer sub-steps than 0.5.
    ``strain_rate`` (overdamped only): rates 4e-4, 2e-4, 1e-4, 5e-5 per tau_pl give mean curves
    within 0.6-0.9% (of the peak) of the quasi-static curve and of each other (n = 24, 2 seeds,
    ``benchmarks/bench_rate.py``); point-wise differences of 3-4% come from the timing of single
    stress drops and do not shrink with the rate. An event ends when
    ``tau_m <= tau_final + relaxation_tolerance (tau_yield - tau_final)``. ``resolve_interval``
    sub-steps between exact re-solves of the whole stress field; increments of at most
    ``incremental_max_active`` elements use cached response columns (memory bounded by
    ``cache_megabytes``: unset = sized from the memory available when the run starts,
    :mod:`mcepm.sim.memory`); ``max_substeps_per_avalanche`` guards against runaway avalanches.
    ``prefetch_columns``: compute the response columns of the neighbours of newly plastic elements
    in a background thread while the run goes on (:mod:`mcepm.sim.prefetch`; unset = off: on the
    2-core benchmark machine it made runs 5-30 % slower). Like ``cache_megabytes`` it changes speed,
    never a result.
    ``response_backend``: ``"exact"`` (default: every sub-step adds the exact stress change at every
    element) or the named approximation ``"near_field"`` (:mod:`mcepm.sim.near_field`): the change
    within ``near_radius`` mesh spacings of each increment every sub-step, the rest exactly but up
    to ``far_field_interval - 1`` sub-steps late (and always before an avalanche ends), or
    ``"continuum_far_field"`` (periodic cell only): the same, with the late far part taken from the
    periodic continuum Eshelby kernel by FFT instead of a solve (:mod:`mcepm.sim.far_grid`; the
    exact re-solves every ``resolve_interval`` sub-steps still restore the finite-element field).
    ``"coarse_far_field"`` (both geometries) takes the late far part from one solve on a mesh of
    the same sample ``coarse_factor`` times coarser (same boundary conditions, so the biaxial
    sample's platens and membrane are carried), spread and read by a moving least-squares fit over
    ``coarse_fit`` coarse spacings (:mod:`mcepm.sim.coarse_far_field`; tapered as the continuum
    backend's late part: each element's own coarse field within ``near_radius`` is taken off at
    the flush). ``coarse_factor`` in ``(1, 8]`` (the coarse mesh keeps at least 8 cells across),
    ``coarse_fit`` in ``[0.5, 4]``. The coarse mesh is built by the sample's own recipe with
    ``round(n / coarse_factor)`` cells across, from a generator seeded by ``(seed, 1)``. All
    three change results (``near_field`` at interval 1 is the exact model to rounding) and are
    recorded in the run file.
    ``near_field_construction`` (near-field backends): ``"on_demand"`` (default: an element's near
    field is one solve the first time it yields) or ``"probing"`` (every near field before the run,
    from one solve per class of elements at least ``probe_separation`` mesh spacings apart,
    :mod:`mcepm.sim.probing`, the other members' fields subtracted by the periodic continuum
    kernel or by the coarse field; an approximation of its own, measured there; in the biaxial
    sample only with ``coarse_far_field``). It
    needs ``probe_separation >= 2 near_radius + 8`` (the correction's hand-over must fit between
    a member's near field and the next member's). ``probe_workers``: processes that share the
    probing's block solves (unset = the CPUs this process may use; one where the platform cannot
    fork). Like ``cache_megabytes`` it changes speed, never a result (the same solves, the same
    bits; tested).
    """

    protocol: str = "quasistatic"
    dt: float = 1.0
    strain_rate: float = 1e-4
    relaxation_tolerance: float = 0.01
    resolve_interval: int = 500
    incremental_max_active: int = 48
    cache_megabytes: float | None = None
    max_substeps_per_avalanche: int = 200_000
    prefetch_columns: bool | None = None
    response_backend: str = "exact"
    near_radius: float = 8.0
    far_field_interval: int = 16
    near_field_construction: str = "on_demand"
    probe_separation: float = 32.0
    probe_workers: int | None = None
    coarse_factor: float = 2.0
    coarse_fit: float = 1.25

    def __post_init__(self):
        if self.response_backend not in RESPONSE_BACKENDS:
            raise ValueError(
                f"dynamics.response_backend must be one of {RESPONSE_BACKENDS}, got "
                f"{self.response_backend!r}"
            )
        _set(self, "near_radius", _real("dynamics", "near_radius", self.near_radius, 1.0))
        _set(
            self,
            "far_field_interval",
            _integer("dynamics", "far_field_interval", self.far_field_interval, 1),
        )
        _set(
            self,
            "coarse_factor",
            _real("dynamics", "coarse_factor", self.coarse_factor, 1.0, 8.0, low_open=True),
        )
        _set(
            self,
            "coarse_fit",
            _real("dynamics", "coarse_fit", self.coarse_fit, 0.5, 4.0),
        )
        if self.near_field_construction not in NEAR_FIELD_CONSTRUCTIONS:
            raise ValueError(
                f"dynamics.near_field_construction must be one of {NEAR_FIELD_CONSTRUCTIONS}, "
                f"got {self.near_field_construction!r}"
            )
        _set(
            self,
            "probe_separation",
            _real("dynamics", "probe_separation", self.probe_separation, 1.0),
        )
        if self.near_field_construction == "probing":
            if self.response_backend == "exact":
                raise ValueError(
                    "dynamics.near_field_construction = 'probing' applies to the near-field "
                    "backends; dynamics.response_backend is 'exact'"
                )
            low = 2.0 * self.near_radius + 8.0
            if self.probe_separation < low:
                raise ValueError(
                    f"dynamics.probe_separation must be >= 2 near_radius + 8 = {low:g} mesh "
                    f"spacings with near_radius = {self.near_radius:g}, got "
                    f"{self.probe_separation!r}"
                )
        if self.protocol not in PROTOCOLS:
            raise ValueError(f"dynamics.protocol must be one of {PROTOCOLS}, got {self.protocol!r}")
        _set(self, "dt", _real("dynamics", "dt", self.dt, 0.0, 1.0, low_open=True))
        _set(
            self,
            "strain_rate",
            _real("dynamics", "strain_rate", self.strain_rate, 0.0, low_open=True),
        )
        _set(
            self,
            "relaxation_tolerance",
            _real(
                "dynamics",
                "relaxation_tolerance",
                self.relaxation_tolerance,
                0.0,
                1.0,
                high_open=True,
            ),
        )
        _set(
            self,
            "resolve_interval",
            _integer("dynamics", "resolve_interval", self.resolve_interval, 1),
        )
        _set(
            self,
            "incremental_max_active",
            _integer("dynamics", "incremental_max_active", self.incremental_max_active, 0),
        )
        if self.cache_megabytes is not None:
            _set(
                self,
                "cache_megabytes",
                _real("dynamics", "cache_megabytes", self.cache_megabytes, 0.0),
            )
        _set(
            self,
            "max_substeps_per_avalanche",
            _integer("dynamics", "max_substeps_per_avalanche", self.max_substeps_per_avalanche, 1),
        )
        if self.probe_workers is not None:
            _set(
                self,
                "probe_workers",
                _integer("dynamics", "probe_workers", self.probe_workers, 1),
            )
        if self.prefetch_columns not in (None, True, False):
            raise ValueError(
                f"dynamics.prefetch_columns must be true, false or unset, got "
                f"{self.prefetch_columns!r}"
            )


@dataclass(frozen=True)
class PreparationParameters:
    """Random initial stresses around ``-p I``: random eigenstrains with component standard
    deviation ``stress_spread / (2 mu)`` (``stress_spread`` in units of ``cohesion_mean``),
    elastically equilibrated; elements that would start at or above yield have their eigenstrain
    halved until none does (no plastic event during preparation)."""

    stress_spread: float = 1.0

    def __post_init__(self):
        _set(self, "stress_spread", _real("preparation", "stress_spread", self.stress_spread, 0.0))


@dataclass(frozen=True)
class OutputParameters:
    """What a run records: snapshots at the given strains, the stress history of ``probe_elements``
    (element ids; checked against the mesh size when the model is built) at every recorded instant,
    and checkpoints every ``checkpoint_seconds``."""

    snapshot_strains: tuple = ()
    probe_elements: tuple = ()
    checkpoint_seconds: float = 60.0

    def __post_init__(self):
        strains = _sequence("output", "snapshot_strains", self.snapshot_strains)
        strains = tuple(_real("output", "snapshot_strains", s, 0.0) for s in strains)
        _set(self, "snapshot_strains", tuple(sorted(strains)))
        elements = _sequence("output", "probe_elements", self.probe_elements)
        _set(
            self,
            "probe_elements",
            tuple(_integer("output", "probe_elements", e, 0) for e in elements),
        )
        _set(
            self,
            "checkpoint_seconds",
            _real("output", "checkpoint_seconds", self.checkpoint_seconds, 0.0, low_open=True),
        )


_SECTIONS = {
    "mesh": MeshParameters,
    "material": MaterialParameters,
    "loading": LoadingParameters,
    "dynamics": DynamicsParameters,
    "preparation": PreparationParameters,
    "output": OutputParameters,
}
#: The sections of :class:`RunParameters`, in the order of a run TOML file.
SECTION_NAMES = tuple(_SECTIONS)


@dataclass(frozen=True)
class RunParameters:
    """Everything that defines a run; ``seed`` seeds the mesh, the material and the preparation."""

    mesh: MeshParameters = field(default_factory=MeshParameters)
    material: MaterialParameters = field(default_factory=MaterialParameters)
    loading: LoadingParameters = field(default_factory=LoadingParameters)
    dynamics: DynamicsParameters = field(default_factory=DynamicsParameters)
    preparation: PreparationParameters = field(default_factory=PreparationParameters)
    output: OutputParameters = field(default_factory=OutputParameters)
    seed: int = 0

    def __post_init__(self):
        for name, kind in _SECTIONS.items():
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        _set(self, "seed", _integer("run", "seed", self.seed, 0))
        loading = self.loading
        if self.mesh.geometry == "periodic" and loading.platens is not None:
            raise ValueError(
                "loading.platens applies to mesh.geometry = 'biaxial' only; the "
                "periodic cell has no platens"
            )
        dynamics = self.dynamics
        if dynamics.response_backend == "coarse_far_field":
            coarse_n = round(self.mesh.n / dynamics.coarse_factor)
            if coarse_n < 8:
                raise ValueError(
                    f"dynamics.coarse_factor must be at most mesh.n / 7.5 = "
                    f"{self.mesh.n / 7.5:g} with mesh.n = {self.mesh.n} (the coarse mesh needs "
                    f"at least 8 cells across), got {dynamics.coarse_factor!r}"
                )
        if self.mesh.geometry == "biaxial":
            if self.dynamics.response_backend == "continuum_far_field":
                raise ValueError(
                    "dynamics.response_backend = 'continuum_far_field' uses the "
                    "periodic cell's continuum kernel; for mesh.geometry = 'biaxial' "
                    "use 'exact' or 'near_field'"
                )
            if (
                self.dynamics.near_field_construction == "probing"
                and self.dynamics.response_backend != "coarse_far_field"
            ):
                raise ValueError(
                    "dynamics.near_field_construction = 'probing' subtracts the periodic "
                    "cell's continuum kernel; for mesh.geometry = 'biaxial' use 'on_demand' "
                    "or dynamics.response_backend = 'coarse_far_field'"
                )
            if loading.beta_deg != 0.0:
                raise ValueError(
                    f"loading.beta_deg must be 0 for mesh.geometry = 'biaxial' (the "
                    f"platens fix the loading axis), got {loading.beta_deg!r}"
                )

    def to_dict(self) -> dict:
        """Nested plain dict (TOML/JSON-able) of all parameters."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "RunParameters":
        """Inverse of :meth:`to_dict`; unknown sections or keys, and a section (or ``data``)
        that is not a table, raise ValueError naming them."""
        if not isinstance(data, Mapping):
            raise ValueError(
                f"run parameters must be a table of sections {sorted(_SECTIONS)} and 'seed', "
                f"got {type(data).__name__}"
            )
        data = dict(data)
        unknown = set(data) - set(_SECTIONS) - {"seed"}
        if unknown:
            raise ValueError(
                f"unknown parameter sections {sorted(unknown)}; allowed: "
                f"{sorted(_SECTIONS)} and 'seed'"
            )
        sections = {}
        for name, kind in _SECTIONS.items():
            values = data.get(name, {})
            if not isinstance(values, Mapping):
                raise ValueError(
                    f"[{name}] must be a table of parameters, got {type(values).__name__} "
                    f"{values!r}"
                )
            values = dict(values)
            allowed = {f.name for f in dataclasses.fields(kind)}
            extra = set(values) - allowed
            if extra:
                raise ValueError(
                    f"unknown parameters {sorted(extra)} in [{name}]; allowed: {sorted(allowed)}"
                )
            sections[name] = kind(**values)
        return cls(**sections, seed=data.get("seed", 0))

    def replace(self, **changes) -> "RunParameters":
        """Copy with ``section__key=value`` or ``seed=...`` changes, e.g.
        ``material__phi_deg=30``."""
        sections = {name: getattr(self, name) for name in _SECTIONS}
        seed = changes.pop("seed", self.seed)
        per_section: dict[str, dict] = {}
        for key, value in changes.items():
            section, _, name = key.partition("__")
            if section not in sections or not name:
                raise ValueError(f"replace() keys are 'section__name' or 'seed', got {key!r}")
            allowed = [f.name for f in dataclasses.fields(sections[section])]
            if name not in allowed:
                raise ValueError(f"unknown parameter {key!r}; {section} has: {', '.join(allowed)}")
            per_section.setdefault(section, {})[name] = value
        for section, values in per_section.items():  # together: checks that join fields hold
            sections[section] = dataclasses.replace(sections[section], **values)
        return RunParameters(**sections, seed=seed)


def load_toml(path: str | Path) -> RunParameters:
    """Read :class:`RunParameters` from a TOML file (missing keys keep their defaults); a file that
    does not exist, cannot be read or is not TOML raises ValueError naming it."""
    from mcepm.common.input_files import read_toml

    data = read_toml(path, what="config file")
    return RunParameters.from_dict(data)


def nominal_yield_strain(
    material: MaterialParameters, loading: LoadingParameters, geometry: str = "periodic"
) -> float:
    """The strain unit ``eps_y`` of presets, sweeps (``strain_unit = "eps_y"``) and progress bars
    (``k eps_y`` of a run: :func:`yield_strain_multiple`).

    Periodic cell: ``(p sin(phi) + c_mean cos(phi)) / (2 mu)``, the shear strain at which a uniform
    sample of mean cohesion yields (the paper's ``eps_y = sigma_y/(2 mu)`` uses the *measured*
    strength; this local-strength estimate is only a unit). Biaxial sample: the axial shortening
    at which a uniform sample of mean cohesion yields, ``2 q_y / E'`` with
    ``q_y = (p sin(phi) + c_mean cos(phi)) / (1 - sin(phi))`` (the mean stress ``s = p + q``
    rises with the deviator ``q``) and ``E' = 4 K mu / (K + mu)``; measured peaks lie near
    ``0.6`` of it (disorder: weak elements yield first).
    """
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    strength = loading.pressure * math.sin(material.phi) + material.cohesion_mean * math.cos(
        material.phi
    )
    strength = max(strength, material.cohesion_mean * math.cos(material.phi))
    moduli = ElasticModuli(mu=material.mu, K=material.K)
    if geometry == "periodic":
        return moduli.loading_strain(strength, geometry)
    return moduli.loading_strain(strength / (1.0 - math.sin(material.phi)), geometry)  # q_y


def yield_strain_multiple(parameters: RunParameters, k: float = 1.0) -> float:
    """``k`` nominal yield strains of a run, in the run's own geometry: what ``k eps_y`` means in
    a preset's length, a suite plan, a figure's run, a sweep spec with ``strain_unit = "eps_y"``,
    a progress bar and an export's strain bins (the one place that picks the geometry's unit).

    ``eps_y`` is :func:`nominal_yield_strain` of ``parameters.material`` and
    ``parameters.loading`` for ``parameters.mesh.geometry``: the periodic cell's shear strain or
    the biaxial sample's axial shortening (about 3.84 and 61.4 at the defaults ``p = 8``,
    ``phi = 65``, ``K = 2``).
    """
    return k * nominal_yield_strain(
        parameters.material, parameters.loading, parameters.mesh.geometry
    )


#: Names of the run presets (:mod:`mcepm.sim.presets`, the registry the suite plans, the figures'
#: sample sets and sweep specs read too).
PRESET_NAMES = preset_names("runs")


def preset_size(name: str, geometry: str | None = None) -> int:
    """``mesh.n`` of run preset ``name`` for ``geometry`` (its :class:`~mcepm.sim.presets.RunSizes`
    in the registry :data:`mcepm.sim.presets.PRESETS`; None: the preset's default geometry);
    ValueError naming the allowed names."""
    return _run_size(name, geometry)[1].n


def _run_size(name: str, geometry: str | None):
    """``(geometry, RunSize)`` of run preset ``name``; ``geometry`` None is the preset's first
    (``periodic`` where it has one)."""
    sizes = get_preset(name, "runs").runs  # checks the name
    if geometry is None:
        geometry = sizes.geometries[0]
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    if getattr(sizes, geometry) is None:
        raise ValueError(
            f"geometry: run preset {name!r} has no {geometry} run; it has {sizes.geometries}"
        )
    return geometry, getattr(sizes, geometry)


def preset(name: str, geometry: str | None = None, **changes) -> RunParameters:
    """Run preset ``name`` (:data:`PRESET_NAMES`: ``quick``, ``paper``, ``biaxial_quick``,
    ``biaxial_paper``; sizes in the registry :mod:`mcepm.sim.presets`) of ``geometry`` (None: the
    preset's default, ``periodic`` where it has one, else ``biaxial``), with ``changes``
    (``RunParameters.replace`` keywords, e.g. ``loading__pressure=4``) applied first.

    A preset's length is in units of :func:`nominal_yield_strain` of its geometry
    (:func:`yield_strain_multiple`), so it follows changes of the pressure, friction or moduli
    (``quick`` at p = 2 still runs to 3 eps_y of p = 2); an explicit ``loading__strain_max`` wins.
    A size with a ``stress_spread`` (every biaxial sample:
    :data:`mcepm.sim.presets.BIAXIAL_STRESS_SPREAD`) sets ``preparation.stress_spread`` unless
    ``changes`` give it.
    """
    if "mesh__geometry" in changes:  # the preset's sizes and preparation are per geometry
        raise ValueError(
            f"preset {name!r}: give the geometry as preset(name, geometry="
            f"{changes['mesh__geometry']!r}), not as mesh__geometry (the preset's size, length "
            "and preparation depend on it)"
        )
    geometry, size = _run_size(name, geometry)  # checks both names
    prepared = {}
    if size.stress_spread is not None:
        prepared = {"preparation__stress_spread": size.stress_spread}
    base = (
        RunParameters()
        .replace(mesh__geometry=geometry, mesh__n=size.n, **prepared)
        .replace(**changes)
    )
    if "loading__strain_max" in changes:
        return base
    return base.replace(loading__strain_max=yield_strain_multiple(base, size.strain))
