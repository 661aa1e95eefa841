"""The static context of a run (mesh, factorised elasticity, loading path) and the frozen state.

:class:`Model` holds everything that does not change during a run; :class:`ModelState` everything
that does. Step functions in :mod:`mcepm.sim.dynamics` map ``(model, state, rng) -> state``.

Loading of the periodic cell: the macroscopic strain is ``E(eps) = -(p / 2K) I + eps * R(beta)
(e1 e1 - e2 e2) R(beta)^T`` (confining pressure ``p`` from the volumetric part; area-preserving
axial shear ``eps`` along the loading axes rotated by ``beta`` from the box axes). A uniform
eigenstrain produces no fluctuation, so changing ``eps`` shifts every element stress by the same
``C : dE`` without a solve. Macroscopic stresses are reported in the loading frame:
``sigma_load + i sigma_xy_load = (sigma + i sigma_xy) exp(-2 i beta)``; ``p`` is frame independent.

Loading of the biaxial sample (``mesh.geometry = "biaxial"``, :mod:`mcepm.sim.boundary`): ``eps``
is the axial shortening ``eps_a`` and ``E(eps) = -(p / 2K) I + eps D`` with the uniaxial strain
``D`` (frictionless platens, uniform) or the element field ``D + B w_1`` (rough platens); again no
solve per step. With the extension axis x (lateral) and the compression axis y, the reported
``sigma`` is ``q = (sigma_1 - sigma_3)/2`` and ``p`` is ``s = (sigma_1 + sigma_3)/2`` (compression
positive); :meth:`Model.biaxial_record` adds ``eps_v``, ``sigma_1`` and ``sigma_3``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from mcepm.sim import boundary
from mcepm.sim import near_field as near_field_module
from mcepm.sim.coarse_far_field import CoarseFarField
from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.elasticity import ElasticProblem
from mcepm.sim.far_grid import GridFarField
from mcepm.sim.memory import check_model_fits, column_cache_bytes
from mcepm.sim.mesh import PeriodicMesh, build_periodic_mesh
from mcepm.sim.mesh_rectangle import RectangleMesh, build_rectangle_mesh
from mcepm.sim.near_field import NEAR_FIELD_BLOCK_RHS, NearFieldResponse
from mcepm.sim.parameters import RunParameters
from mcepm.sim.periodic_kernel import periodic_eshelby_kernel
from mcepm.sim.response import StressResponse


@dataclass(frozen=True, eq=False)
class Model:
    """Static context: parameters, mesh, factorised elasticity and the loading path.

    Attributes
    ----------
    parameters : RunParameters
    mesh : PeriodicMesh or RectangleMesh
    problem : ElasticProblem
    response : StressResponse
    areas : ndarray ``(n_el,)``; total_area : float
    macro_base : ndarray ``(3,)``
        Voigt macroscopic strain at ``eps = 0`` (the confinement).
    macro_direction : ndarray ``(3,)`` or ``(3, n_el)``
        Voigt ``dE/d eps``: traceless unit axial shear along the loading axes (periodic), the
        uniaxial strain ``D`` (biaxial, frictionless platens) or its field (rough platens).
    stress_per_strain : ndarray ``(3,)`` or ``(3, n_el)``
        Voigt stress change per unit ``eps`` (``C : dE/d eps``), uniform or per element.
    near_field : NearFieldResponse or None
        The ``near_field`` backend's operator (:mod:`mcepm.sim.near_field`); None for the exact
        model (``dynamics.response_backend = "exact"``).
    """

    parameters: RunParameters
    mesh: PeriodicMesh | RectangleMesh
    problem: ElasticProblem
    response: StressResponse
    areas: np.ndarray
    total_area: float
    macro_base: np.ndarray
    macro_direction: np.ndarray
    stress_per_strain: np.ndarray
    near_field: NearFieldResponse | None = None

    @property
    def n_el(self) -> int:
        """Number of elements (the blocks of the model)."""
        return self.mesh.n_el

    @property
    def biaxial(self) -> bool:
        """Whether the sample is the biaxial test's (platens and membrane) or the periodic cell."""
        return self.parameters.mesh.geometry == "biaxial"

    @property
    def loading_rate(self) -> np.ndarray:
        """:attr:`stress_per_strain` shaped to add to a stress ``(3, n_el)``: ``(3, 1)`` or
        ``(3, n_el)``."""
        rate = self.stress_per_strain
        return rate[:, None] if rate.ndim == 1 else rate

    def mean_stress(self, stress: np.ndarray) -> np.ndarray:
        """Area-weighted mean ``(3,)`` Voigt of element stresses ``(3, n_el)``."""
        return stress @ self.areas / self.total_area

    def biaxial_record(
        self, stress: np.ndarray, eigenstrain: np.ndarray, *, mean: np.ndarray | None = None
    ) -> tuple:
        """``(eps_v, sigma_1, sigma_3)`` of a biaxial sample: the area change from the confined
        reference (> 0 dilation), and the axial and lateral mean stresses (compression positive;
        ``sigma_1`` is the platen force per unit width, ``sigma_3`` the mean lateral stress:
        ``= p`` by equilibrium between frictionless platens; rough platens carry shear, which moves
        it off p). ``mean``: :meth:`mean_stress` of ``stress`` if the caller has it already."""
        if mean is None:
            mean = self.mean_stress(stress)
        eps_v = boundary.macroscopic_volumetric_strain(
            stress,
            eigenstrain,
            self.areas,
            self.problem.moduli,
            self.parameters.loading.pressure,
            self.total_area,
        )
        return eps_v, float(-mean[1]), float(-mean[0])

    def macro_strain(self, strain: float) -> np.ndarray:
        """Voigt macroscopic strain ``E(eps)``, shape ``(3,)`` (or ``(3, n_el)``, rough platens)."""
        direction = self.macro_direction
        if direction.ndim == 1:
            return self.macro_base + strain * direction
        return self.macro_base[:, None] + strain * direction

    def exact_stress(self, strain: float, eigenstrain: np.ndarray) -> np.ndarray:
        """Element stresses ``(3, n_el)`` by a full solve for Voigt eigenstrains ``(3, n_el)``."""
        u = self.problem.solve_load(self.problem.load_from_voigt(eigenstrain))
        return self.problem.stress_from_voigt(self.macro_strain(strain), u, eigenstrain)

    def macroscopic_stress(
        self, stress: np.ndarray, *, mean: np.ndarray | None = None
    ) -> tuple[float, float, float]:
        """Area-weighted mean ``(sigma, p, sigma_xy)`` in the loading frame (``mean``: as in
        :meth:`biaxial_record`)."""
        if mean is None:
            mean = self.mean_stress(stress)
        pressure = -0.5 * (mean[0] + mean[1])
        sigma, sigma_xy = 0.5 * (mean[0] - mean[1]), mean[2]
        beta = self.parameters.loading.beta
        cos_b, sin_b = np.cos(2 * beta), np.sin(2 * beta)
        return (
            float(cos_b * sigma + sin_b * sigma_xy),
            float(pressure),
            float(-sin_b * sigma + cos_b * sigma_xy),
        )


def build_mesh(
    parameters: RunParameters, *, n: int | None = None, stream: int = 0
) -> PeriodicMesh | RectangleMesh:
    """The run's mesh: the periodic cell or the biaxial rectangle of ``parameters.mesh``, from the
    generator ``numpy.random.default_rng([parameters.seed, stream])`` (what :func:`build_model`
    meshes, ``stream = 0``; cheap next to the factorisation, so an analysis can rebuild a run's
    mesh from its parameters). ``n``: cells across instead of ``mesh.n`` (the coarse far field's
    mesh, ``stream = 1``)."""
    mesh_parameters = parameters.mesh
    builder = build_rectangle_mesh if mesh_parameters.geometry == "biaxial" else build_periodic_mesh
    return builder(
        mesh_parameters.n if n is None else n,
        lx=mesh_parameters.lx,
        ly=mesh_parameters.height,  # the periodic cell's ly, or the biaxial sample's aspect x lx
        rng=np.random.default_rng([parameters.seed, stream]),
        smoothing_sweeps=mesh_parameters.smoothing_sweeps,
    )


def elastic_problem(parameters: RunParameters, mesh, moduli, backend: str = "auto"):
    """The :class:`ElasticProblem` of ``mesh`` in the run's geometry: periodic, or the biaxial
    sample's platens fixed as ``loading.platens`` says."""
    if parameters.mesh.geometry != "biaxial":
        return ElasticProblem(mesh, moduli, backend=backend)
    fixed = boundary.fixed_dofs(mesh, parameters.loading.platen_mode())
    return ElasticProblem(mesh, moduli, backend=backend, fixed_dofs=fixed)


def coarse_far_field(
    parameters: RunParameters, moduli, mesh, volumetric: bool, radius: float, backend="auto"
):
    """The ``coarse_far_field`` backend's far operator: the sample's mesh recipe with
    ``round(n / coarse_factor)`` cells across (a generator seeded by ``(seed, 1)``), the same
    boundary conditions, moduli and solver ``backend``, its exact stress response (no column
    cache), and the fit's spreading and reading onto ``mesh``'s centroids
    (:class:`CoarseFarField`)."""
    dynamics = parameters.dynamics
    coarse_n = round(parameters.mesh.n / dynamics.coarse_factor)
    coarse_mesh = build_mesh(parameters, n=coarse_n, stream=1)
    problem = elastic_problem(parameters, coarse_mesh, moduli, backend)
    response = StressResponse(problem, volumetric=volumetric, cache_bytes=0.0)
    grid = CoarseFarField(
        response, mesh.centroids(), mesh.areas(), radius=radius, fit=dynamics.coarse_fit
    )
    grid.column_table()  # before any fork: the near-field builders share its columns
    return grid


def build_model(parameters: RunParameters, *, backend: str = "auto") -> Model:
    """Mesh (:func:`build_mesh`), factorise, and set the loading path. A model that cannot fit the
    machine's memory is refused first (:mod:`mcepm.sim.memory`)."""
    check_model_fits(parameters)
    material = parameters.material
    moduli = ElasticModuli(mu=material.mu, K=material.K)
    mesh = build_mesh(parameters)
    problem = elastic_problem(parameters, mesh, moduli, backend)
    if parameters.mesh.geometry == "biaxial":
        platens = parameters.loading.platen_mode()
        direction = (
            boundary.uniaxial_direction(moduli)
            if platens == "frictionless"
            else boundary.rough_loading_strain(problem)
        )
    else:
        beta = parameters.loading.beta
        direction = np.array([np.cos(2 * beta), -np.cos(2 * beta), 2.0 * np.sin(2 * beta)])
    probes = parameters.output.probe_elements
    if probes and max(probes) >= mesh.n_el:
        raise ValueError(
            f"output.probe_elements must lie in [0, {mesh.n_el}) for this mesh, got {max(probes)}"
        )
    volumetric_modes = material.dilatancy > 0
    column_bytes = (3 if volumetric_modes else 2) * 3 * mesh.n_el * 4  # float32 columns
    dynamics = parameters.dynamics
    near = dynamics.response_backend in ("near_field", "continuum_far_field", "coarse_far_field")
    continuum = dynamics.response_backend == "continuum_far_field"
    coarse = dynamics.response_backend == "coarse_far_field"
    cache_bytes = column_cache_bytes(dynamics.cache_megabytes, column_bytes, mesh.n_el)
    if (
        continuum
        or coarse
        or (near and not near_field_module.sparse_flush_fits(column_bytes, mesh.n_el))
    ):
        cache_bytes = 0.0  # the backend's flushes solve or use the kernel: no full column is read
    response = StressResponse(
        problem,
        volumetric=volumetric_modes,
        cache_bytes=cache_bytes,
        block_rhs=NEAR_FIELD_BLOCK_RHS if near else 0,
    )
    radius = dynamics.near_radius * mesh.h
    far_grid = None
    probing = dynamics.near_field_construction == "probing"
    kernel = None
    if continuum or (probing and not coarse):
        kernel = periodic_eshelby_kernel(moduli, mesh.lx, mesh.ly, volumetric=volumetric_modes)
    if continuum:
        far_grid = GridFarField(
            kernel, mesh.centroids(), mesh.areas(), radius=radius, spacing=mesh.h
        )
    if coarse:
        far_grid = coarse_far_field(parameters, moduli, mesh, volumetric_modes, radius, backend)
    near_field = (
        NearFieldResponse(
            response,
            radius=radius,
            interval=dynamics.far_field_interval,
            max_sparse=dynamics.incremental_max_active,
            far_grid=far_grid,
        )
        if near
        else None
    )
    if probing:
        from mcepm.sim.probing import available_workers, probe_near_fields

        probe_near_fields(
            near_field,
            kernel,
            separation=dynamics.probe_separation * mesh.h,
            workers=available_workers(dynamics.probe_workers),
        )
    volumetric = -parameters.loading.pressure / (2.0 * material.K)
    base = np.array([volumetric, volumetric, 0.0])
    stress_per_strain = (
        moduli.hooke(direction[:, None])[:, 0] if direction.ndim == 1 else moduli.hooke(direction)
    )
    areas = mesh.areas()
    return Model(
        parameters,
        mesh,
        problem,
        response,
        areas,
        float(areas.sum()),
        base,
        direction,
        stress_per_strain,
        near_field,
    )


@dataclass(frozen=True, eq=False)
class ModelState:
    """Everything that evolves during a run (arrays are never modified in place).

    Attributes
    ----------
    strain, time : float
        Macroscopic shear strain ``eps`` and time in units of ``tau_pl``.
    substep, avalanche : int
        Synchronous relaxation sub-steps and triggered avalanches so far.
    eigenstrain, stress : ndarray ``(3, n_el)``
        Voigt eigenstrain ``[e_xx, e_yy, 2 e_xy]`` (preparation + plastic) and stress
        ``[s_xx, s_yy, s_xy]`` of every element.
    cohesion : ndarray ``(n_el,)``
    active : bool ndarray ``(n_el,)``
        Elements currently in a plastic event.
    tau_yield, tau_final : ndarray ``(n_el,)``
        ``tau_m`` at the start of the current event and its target (meaningful where ``active``).
    tension : bool ndarray ``(n_el,)``
        The current event started with ``p < 0`` (meaningful where ``active``).
    plastic_strain : ndarray ``(n_el,)``
        Accumulated ``sum |d eps_p|``.
    event_count : int ndarray ``(n_el,)``
        Completed events per element.
    far_pending : ndarray ``(3, n_el)`` or None
        ``near_field`` backend only: the Voigt eigenstrain increments whose far field has not been
        applied yet (:mod:`mcepm.sim.near_field`); None for the exact model (and then absent from
        :meth:`as_dict` and from run files, which stay as they were).
    """

    strain: float
    time: float
    substep: int
    avalanche: int
    eigenstrain: np.ndarray
    stress: np.ndarray
    cohesion: np.ndarray
    active: np.ndarray
    tau_yield: np.ndarray
    tau_final: np.ndarray
    tension: np.ndarray
    plastic_strain: np.ndarray
    event_count: np.ndarray
    far_pending: np.ndarray | None = None

    ARRAYS = (
        "eigenstrain",
        "stress",
        "cohesion",
        "active",
        "tau_yield",
        "tau_final",
        "tension",
        "plastic_strain",
        "event_count",
    )
    SCALARS = ("strain", "time", "substep", "avalanche")

    def replace(self, **changes) -> "ModelState":
        """A new state with some fields changed."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        """Plain dict of all fields (for checkpoints); ``far_pending`` only when it is set."""
        data = {name: getattr(self, name) for name in self.SCALARS + self.ARRAYS}
        if self.far_pending is not None:
            data["far_pending"] = self.far_pending
        return data

    @classmethod
    def from_dict(cls, data: dict) -> "ModelState":
        """Inverse of :meth:`as_dict` (types restored)."""
        scalars = {
            "strain": float(data["strain"]),
            "time": float(data["time"]),
            "substep": int(data["substep"]),
            "avalanche": int(data["avalanche"]),
        }
        arrays = {name: np.array(data[name]) for name in cls.ARRAYS}
        pending = data.get("far_pending")
        return cls(
            **scalars,
            **arrays,
            far_pending=None if pending is None else np.array(pending, dtype=float),
        )

    def equal(self, other: "ModelState") -> bool:
        """Bit-for-bit equality of every field."""
        if (self.far_pending is None) != (other.far_pending is None):
            return False
        return (
            all(getattr(self, n) == getattr(other, n) for n in self.SCALARS)
            and all(np.array_equal(getattr(self, n), getattr(other, n)) for n in self.ARRAYS)
            and (self.far_pending is None or np.array_equal(self.far_pending, other.far_pending))
        )


class WorkingState:
    """A mutable copy of a :class:`ModelState` (the same fields, arrays owned by it) that the run
    loop advances in place (:mod:`mcepm.sim.dynamics`' ``*_in_place`` functions), so a sub-step
    copies no field; :meth:`freeze` gives an immutable :class:`ModelState` again.

    One more attribute, not part of the state: ``below_yield`` (bool), True when every element not
    in ``active`` is known to be below yield at the current stress and cohesion. A relaxation
    sub-step sets it (it starts every element at or above yield); a new working state and
    :func:`mcepm.sim.dynamics.load_in_place` clear it. While it holds, a sub-step of the
    near-field backends yield-tests only the elements whose stress it changes (the same elements
    start as if it tested all); code that changes ``stress``, ``cohesion`` or ``active`` otherwise
    must clear it. And ``active_elements``: ``np.flatnonzero(active)`` (sorted int64), kept by
    :mod:`mcepm.sim.dynamics` wherever it changes ``active`` (a sub-step reads it instead of
    scanning every element); code that changes ``active`` otherwise must set it again."""

    __slots__ = (
        ModelState.SCALARS
        + ModelState.ARRAYS
        + (
            "far_pending",
            "below_yield",
            "active_elements",
        )
    )

    def __init__(self, state: ModelState):
        for name in ModelState.SCALARS:
            setattr(self, name, getattr(state, name))
        for name in ModelState.ARRAYS:
            setattr(self, name, getattr(state, name).copy())
        self.far_pending = None if state.far_pending is None else state.far_pending.copy()
        self.below_yield = False  # not known for a state from outside
        self.active_elements = np.flatnonzero(self.active)

    def freeze(self, *, copy: bool = True) -> ModelState:
        """A :class:`ModelState` of the current values; ``copy=False`` hands over the arrays
        (this object must not be advanced afterwards)."""
        arrays = {name: getattr(self, name) for name in ModelState.ARRAYS}
        arrays["far_pending"] = self.far_pending
        if copy:
            arrays = {
                name: None if value is None else value.copy() for name, value in arrays.items()
            }
        return ModelState(**{name: getattr(self, name) for name in ModelState.SCALARS}, **arrays)
