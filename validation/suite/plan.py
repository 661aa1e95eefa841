"""What the acceptance suite simulates: physical cases, presets (sizes), row families, run plans.

The named plans (:data:`PRESETS`: ``quick``, ``paper`` and the figures' test-size ``tiny``) are the
``suite`` parts of the preset registry :mod:`mcepm.sim.presets`.

Run groups (all at ``p = 8`` unless stated, local friction ``phi``, dilatancy ``d``)
-----------------------------------------------------------------------------------
* ``prepeak:<case>`` -- runs to ``prepeak_strain_frac`` nominal ``eps_y`` (past the measured yield
  strain), for ``C(r, d_eps)`` and ``theta_max``. Cases ``phi65``, ``phi30``, ``phi0``,
  ``phi65_dilatancy0.2``.
* ``postpeak:<case>`` -- runs to ``postpeak_strain_frac`` nominal ``eps_y``, for ``S(r)``,
  ``theta_sh``, the band persistence and the stress-strain rows; cases ``phi65``,
  ``phi65_dilatancy0.2`` and ``phi30``.
* ``envelope:p<P>`` -- ``phi = 65``, ``beta = 0``, pressures ``envelope_pressures``, runs as long as
  the post-peak ones; with the ``postpeak:phi65`` runs (``p = 8``) they give the failure envelope.
* ``biaxial:<case>`` (families :data:`BIAXIAL_FAMILIES`) -- the biaxial test's 1 x 2 sample
  (frictionless platens, ``biaxial_n`` across, prepared with ``biaxial_stress_spread``),
  ``biaxial_samples`` runs to ``biaxial_strain_frac`` nominal biaxial ``eps_y``; cases ``phi65``,
  ``phi30``; each run gives theta_max before the peak and theta_sh after it; with
  ``biaxial_envelope:p<P>`` (``phi = 65``) the biaxial envelope. No loading angle: the band
  direction is free.

Every group with an angle observable spreads its runs over several loading angles ``beta``
(the periodic box only admits band directions ``atan(k ly / (m lx))``) and angles are reduced in
the loading frame. Seeds: ``preset.seed + k`` for the ``k``-th run of a group.

``SuitePreset.overrides`` (``mcepm validate --set section.name=value``) changes a model rule of
every simulated group, e.g. the stress drop ``material.stress_drop`` or the sub-step
``dynamics.dt``, to measure whether a row depends on a choice the paper leaves open. Parameters the
plan sets itself (:data:`PLAN_OWNED`: size, pressure, loading angle, strain, friction, dilatancy,
seed) cannot be overridden, since the rows compare them with their theory. The far-field rows are
elastic checks at ``K/mu = 2`` and ignore the overrides.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from mcepm.sim.presets import BIAXIAL_STRESS_SPREAD, get_preset, preset_names


@dataclass(frozen=True)
class Case:
    """A physical case of the suite: its key (row-name suffix), local friction, dilatancy."""

    key: str
    phi_deg: float
    dilatancy: float = 0.0

    def changes(self) -> dict:
        """``RunParameters.replace`` keywords of the case."""
        return {"material__phi_deg": self.phi_deg, "material__dilatancy": self.dilatancy}


PREPEAK_CASES = (
    Case("phi65", 65.0),
    Case("phi30", 30.0),
    Case("phi0", 0.0),
    Case("phi65_dilatancy0.2", 65.0, 0.2),
)
#: Post-peak cases. ``phi30`` (added on 2026-12-13, ba103d9, before any phi = 30 post-peak run)
#: gives theta_sh a second friction angle (theory 52.24 deg), with the phi = 65 tolerance and
#: reasons.
POSTPEAK_CASES = (Case("phi65", 65.0), Case("phi65_dilatancy0.2", 65.0, 0.2), Case("phi30", 30.0))


#: Held-out cases of ``inverse_roundtrip`` (rows_inverse.py): local (phi, d) that are not points of
#: the calibration grid (examples/calibration.toml: phi 15-75, d 0, 0.1, 0.2, seeds 600-601);
#: their runs use the suite's own seeds. Fixed before any of their runs.
ROUNDTRIP_CASES = (Case("phi40_dilatancy0.05", 40.0, 0.05), Case("phi60_dilatancy0.15", 60.0, 0.15))


#: Cases of the biaxial test (``biaxial:<case>``: p = 8, runs through the peak into the residual
#: regime; they give theta_sh, the final band, theta_max before the peak, and with
#: ``biaxial_envelope:p<P>`` the envelope).
BIAXIAL_CASES = (Case("phi65", 65.0), Case("phi30", 30.0))
#: Final strain of each biaxial case in units of ``SuitePreset.biaxial_strain_frac`` nominal eps_y:
#: the nominal unit over-estimates the measured yield strain by a friction-dependent factor (the
#: peak is at about 0.44 nominal eps_y at phi = 65 and 0.75 at phi = 30, first quick runs), so
#: phi = 30 runs go 1.8 times further to reach the late S(r) windows (>= 2 measured eps_y) too:
#: about 3.4 (phi = 65) and 3.6 (phi = 30) measured eps_y at the quick preset.
BIAXIAL_STRAIN_SCALE = {"phi65": 1.0, "phi30": 1.8}
#: Final strain of the biaxial round-trip runs, in units of ``SuitePreset.biaxial_strain_frac``
#: nominal eps_y: the phi = 30 length at every friction, the protocol of the biaxial calibration
#: (``examples/calibration_biaxial.toml``: 2.7 nominal eps_y at the quick preset), so that the
#: held-out runs are measured as the table's points were.
BIAXIAL_ROUNDTRIP_STRAIN_SCALE = BIAXIAL_STRAIN_SCALE["phi30"]

#: Run parameters set by the plan (``section.name``); ``SuitePreset.overrides`` refuses them.
PLAN_OWNED = (
    "mesh.n",
    "loading.pressure",
    "loading.beta_deg",
    "loading.strain_max",
    "material.phi_deg",
    "material.dilatancy",
    "seed",
    "mesh.geometry",
)


@dataclass(frozen=True)
class SuitePreset:
    """Sizes of a validation run (the named ones: :data:`PRESETS`, from the preset registry
    :mod:`mcepm.sim.presets`, which gives the reasons behind each choice).

    ``overrides``: ``(("section.name", value), ...)`` applied to every simulated run (see the
    module docstring); validated here, so a bad name or value fails before any run starts."""

    name: str
    n: int
    prepeak_betas: tuple[float, ...]
    prepeak_samples: int
    prepeak_strain_frac: float
    postpeak_betas: tuple[float, ...]
    postpeak_samples: int
    postpeak_strain_frac: float
    envelope_pressures: tuple[float, ...] = (4.0, 12.0, 16.0)
    envelope_samples: int = 3
    pressure: float = 8.0
    far_field_n: int = 80
    far_field_sources: int = 8
    n_boot: int = 400
    seed: int = 0
    overrides: tuple[tuple[str, object], ...] = ()
    # the biaxial families: sample width resolution, samples per case, final axial strain in
    # nominal biaxial eps_y (mcepm.sim.parameters.nominal_yield_strain), samples per extra
    # envelope pressure, the samples' preparation.stress_spread (the registry's presets:
    # mcepm.sim.presets.BIAXIAL_STRESS_SPREAD; an override of preparation.stress_spread wins)
    biaxial_n: int = 24
    biaxial_samples: int = 4
    biaxial_strain_frac: float = 1.5
    biaxial_envelope_samples: int = 2
    biaxial_stress_spread: float = BIAXIAL_STRESS_SPREAD
    # the families run when none are named (None: DEFAULT_FAMILIES); names as ``only`` takes them
    families: tuple[str, ...] | None = None

    def __post_init__(self):
        if self.overrides:
            object.__setattr__(self, "overrides", _checked_overrides(self.overrides))
        for name, low in (
            ("biaxial_n", 8),
            ("biaxial_samples", 1),
            ("biaxial_envelope_samples", 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
        if not self.biaxial_strain_frac > 0:
            raise ValueError(f"biaxial_strain_frac must be > 0, got {self.biaxial_strain_frac!r}")
        spread = self.biaxial_stress_spread
        if isinstance(spread, bool) or not isinstance(spread, (int, float)) or not spread >= 0:
            raise ValueError(f"biaxial_stress_spread must be a number >= 0, got {spread!r}")
        if self.families is not None:
            if isinstance(self.families, str):
                raise ValueError(
                    f"families must be a sequence of row families, got {self.families!r}"
                )
            object.__setattr__(self, "families", tuple(self.families))
            selected_families(None, self)  # names the unknown ones, as 'families'

    def replace(self, **changes) -> "SuitePreset":
        return dataclasses.replace(self, **changes)


#: Row families selectable with ``only`` and the run groups each needs.
FAMILIES = {
    "far_field": (),
    **{f"theta_max_{c.key}": (f"prepeak:{c.key}",) for c in PREPEAK_CASES},
    **{f"theta_sh_{c.key}": (f"postpeak:{c.key}",) for c in POSTPEAK_CASES},
    "stress_strain": ("postpeak:phi65",),
    "envelope": ("postpeak:phi65", "envelope"),
    # the biaxial test (names fixed when its rows were added, 016a324)
    "theta_sh_biaxial_phi65": ("biaxial:phi65",),
    "theta_sh_biaxial_phi30": ("biaxial:phi30",),
    "theta_max_biaxial_phi65": ("biaxial:phi65",),
    "phi_r_biaxial": ("biaxial:phi65", "biaxial_envelope"),
    # cos 2theta_sh / cos 2theta_max of the post-peak runs (rows_consistency.py; no runs of their
    # own). Last, so that the other families keep their bootstrap streams (family_rng counts
    # positions).
    **{f"angle_consistency_{key}": (f"postpeak:{key}",) for key in ("phi65", "phi30")},
    # local (phi, d) inferred from the measured angles and phi_r, against the truth
    # (rows_inverse.py)
    "inverse_roundtrip": tuple(
        f"{stage}:{c.key}" for c in ROUNDTRIP_CASES for stage in ("roundtrip", "roundtrip_envelope")
    ),
    # both angles of the biaxial runs (added 2026-12-25 with the prepared stress spread that gives
    # the sample pre-peak activity; after the others, which keep their bootstrap streams)
    "theta_max_biaxial_phi30": ("biaxial:phi30",),
    **{f"angle_consistency_biaxial_{key}": (f"biaxial:{key}",) for key in ("phi65", "phi30")},
    # the inverse round trip in the experiment's geometry, by its calibration
    # (examples/calibration_biaxial.toml; rows_inverse.py)
    "inverse_roundtrip_biaxial": tuple(
        f"{stage}:{c.key}"
        for c in ROUNDTRIP_CASES
        for stage in ("roundtrip_biaxial", "roundtrip_biaxial_envelope")
    ),
}
#: The biaxial test's families (``only`` names them all as ``"biaxial"``).
BIAXIAL_FAMILIES = (
    "theta_sh_biaxial_phi65",
    "theta_sh_biaxial_phi30",
    "theta_max_biaxial_phi65",
    "phi_r_biaxial",
    "theta_max_biaxial_phi30",
    "angle_consistency_biaxial_phi65",
    "angle_consistency_biaxial_phi30",
    "inverse_roundtrip_biaxial",
)
#: Families run when none are named and the preset names none (``SuitePreset.families``): all of
#: them, the periodic cell's and the biaxial sample's.
DEFAULT_FAMILIES = tuple(FAMILIES)


@dataclass(frozen=True)
class RunSpec:
    """One planned run: its group and parameters."""

    group: str
    parameters: object  # RunParameters


def _checked_overrides(overrides) -> tuple[tuple[str, object], ...]:
    """``overrides`` as a tuple of ``(name, value)`` pairs, or ValueError naming the bad entry."""
    from mcepm.sim.parameters import RunParameters
    from mcepm.sweep.spec import SpecError, check_parameter_name

    try:  # lists (TOML arrays, Python callers) become tuples: the preset stays hashable
        pairs = tuple(
            (name, tuple(value) if isinstance(value, list) else value) for name, value in overrides
        )
    except (TypeError, ValueError):
        raise ValueError(f"overrides must be (name, value) pairs, got {overrides!r}") from None
    names = [name for name, _ in pairs]
    for name in names:
        if name in PLAN_OWNED:
            raise ValueError(
                f"overrides: {name!r} is set by the validation plan and cannot be "
                f"overridden (plan-owned: {', '.join(PLAN_OWNED)}); use --n, "
                "--betas or --samples for the sizes"
            )
        try:
            check_parameter_name("overrides", name)
        except SpecError as error:
            raise ValueError(str(error)) from None
    if len(set(names)) != len(names):
        raise ValueError(f"overrides: a parameter is given twice: {names}")
    RunParameters().replace(**_changes(pairs))  # the parameter dataclasses validate the values
    return pairs


def _changes(overrides) -> dict:
    return {name.replace(".", "__"): value for name, value in overrides}


def _base_parameters(preset: SuitePreset):
    from mcepm.sim.parameters import RunParameters

    return RunParameters().replace(
        mesh__n=preset.n, loading__pressure=preset.pressure, **_changes(preset.overrides)
    )


def _base_biaxial(preset: SuitePreset):
    from mcepm.sim.parameters import RunParameters

    return RunParameters().replace(
        mesh__geometry="biaxial",
        mesh__n=preset.biaxial_n,
        loading__pressure=preset.pressure,
        **{
            "preparation__stress_spread": preset.biaxial_stress_spread,
            **_changes(preset.overrides),
        },
    )


def _with_strain(parameters, frac: float):
    """``parameters`` run to ``frac`` nominal eps_y of their own geometry."""
    from mcepm.sim.parameters import yield_strain_multiple

    return parameters.replace(loading__strain_max=yield_strain_multiple(parameters, frac))


def family_rng(preset: SuitePreset, family: str):
    """The bootstrap random stream of one row family: ``default_rng([seed, 11, k])`` with ``k`` the
    family's position in :data:`FAMILIES`, so a row's interval does not depend on which other
    families were selected (``--only``) and the figures reproduce the suite's intervals."""
    import numpy as np

    if family not in FAMILIES:
        raise ValueError(f"family: unknown row family {family!r}; choose from {sorted(FAMILIES)}")
    return np.random.default_rng([preset.seed, 11, list(FAMILIES).index(family)])


def selected_families(only: Sequence[str] | None, preset: SuitePreset | None = None) -> list[str]:
    """Validated family names (if ``only`` is None: ``preset.families``, else
    :data:`DEFAULT_FAMILIES`; ``"biaxial"`` stands for :data:`BIAXIAL_FAMILIES`)."""
    if only is None and preset is not None and preset.families is not None:
        only = preset.families
    if only is None:
        return list(DEFAULT_FAMILIES)
    where = "only" if preset is None or only is not preset.families else "families"
    if isinstance(only, str) or not all(isinstance(name, str) for name in only):
        raise ValueError(f"{where}: row family names (strings), got {only!r}")
    names = [name.strip() for name in only if name.strip()]
    if not names:
        raise ValueError(f"{where}: name at least one row family; choose from {sorted(FAMILIES)}")
    names = list(
        dict.fromkeys(
            n for name in names for n in (BIAXIAL_FAMILIES if name == "biaxial" else (name,))
        )
    )
    unknown = [name for name in names if name not in FAMILIES]
    if unknown:
        raise ValueError(f"{where}: unknown row families {unknown}; choose from {sorted(FAMILIES)}")
    return names


#: The suite plan of each preset name that has one (quick, paper, tiny, biaxial_quick,
#: biaxial_paper), built from the registry :data:`mcepm.sim.presets.PRESETS` (where each plan's
#: sizes are given with their reasons).
PRESETS = {
    name: SuitePreset(name=name, **get_preset(name, "suite").suite)
    for name in preset_names("suite")
}


def plan_runs(preset: SuitePreset, only: Sequence[str] | None = None) -> list[RunSpec]:
    """The runs the selected families need (each parameter set once)."""
    groups = {g for fam in selected_families(only, preset) for g in FAMILIES[fam]}
    base = _base_parameters(preset)
    specs: list[RunSpec] = []
    for stage, cases, strain_frac, betas, samples in (
        (
            "prepeak",
            PREPEAK_CASES,
            preset.prepeak_strain_frac,
            preset.prepeak_betas,
            preset.prepeak_samples,
        ),
        (
            "postpeak",
            POSTPEAK_CASES,
            preset.postpeak_strain_frac,
            preset.postpeak_betas,
            preset.postpeak_samples,
        ),
    ):
        for case in cases:
            group = f"{stage}:{case.key}"
            if group not in groups:
                continue
            params = _with_strain(base.replace(**case.changes()), strain_frac)
            seeds = iter(range(preset.seed, preset.seed + len(betas) * samples))
            specs.extend(
                RunSpec(group, params.replace(loading__beta_deg=beta, seed=next(seeds)))
                for beta in betas
                for _ in range(samples)
            )
    biaxial = _base_biaxial(preset) if any("biaxial" in g for g in groups) else None
    for case in BIAXIAL_CASES:
        if f"biaxial:{case.key}" in groups:
            params = _with_strain(
                biaxial.replace(**case.changes()),
                preset.biaxial_strain_frac * BIAXIAL_STRAIN_SCALE[case.key],
            )
            specs.extend(
                RunSpec(f"biaxial:{case.key}", params.replace(seed=preset.seed + k))
                for k in range(preset.biaxial_samples)
            )
    if "biaxial_envelope" in groups:
        for pressure in preset.envelope_pressures:
            params = _with_strain(
                biaxial.replace(loading__pressure=pressure, material__phi_deg=65.0),
                preset.biaxial_strain_frac,
            )
            specs.extend(
                RunSpec(f"biaxial_envelope:p{pressure:g}", params.replace(seed=preset.seed + k))
                for k in range(preset.biaxial_envelope_samples)
            )
    for case in ROUNDTRIP_CASES:  # the biaxial groups' design at p, and their envelope's
        long = preset.biaxial_strain_frac * BIAXIAL_ROUNDTRIP_STRAIN_SCALE
        if f"roundtrip_biaxial:{case.key}" in groups:
            params = _with_strain(biaxial.replace(**case.changes()), long)
            specs.extend(
                RunSpec(f"roundtrip_biaxial:{case.key}", params.replace(seed=preset.seed + k))
                for k in range(preset.biaxial_samples)
            )
        if f"roundtrip_biaxial_envelope:{case.key}" in groups:
            for pressure in preset.envelope_pressures:
                params = _with_strain(
                    biaxial.replace(loading__pressure=pressure, **case.changes()), long
                )
                specs.extend(
                    RunSpec(
                        f"roundtrip_biaxial_envelope:{case.key}",
                        params.replace(seed=preset.seed + k),
                    )
                    for k in range(preset.biaxial_envelope_samples)
                )
    if "envelope" in groups:
        for pressure in preset.envelope_pressures:
            params = _with_strain(
                base.replace(loading__pressure=pressure, material__phi_deg=65.0),
                preset.postpeak_strain_frac,
            )
            for k in range(preset.envelope_samples):
                specs.append(
                    RunSpec(f"envelope:p{pressure:g}", params.replace(seed=preset.seed + k))
                )
    for case in ROUNDTRIP_CASES:  # the post-peak design at p, and the envelope's pressures
        if f"roundtrip:{case.key}" in groups:
            params = _with_strain(base.replace(**case.changes()), preset.postpeak_strain_frac)
            seeds = iter(
                range(
                    preset.seed, preset.seed + len(preset.postpeak_betas) * preset.postpeak_samples
                )
            )
            specs.extend(
                RunSpec(
                    f"roundtrip:{case.key}",
                    params.replace(loading__beta_deg=beta, seed=next(seeds)),
                )
                for beta in preset.postpeak_betas
                for _ in range(preset.postpeak_samples)
            )
        if f"roundtrip_envelope:{case.key}" in groups:
            for pressure in preset.envelope_pressures:
                params = _with_strain(
                    base.replace(loading__pressure=pressure, **case.changes()),
                    preset.postpeak_strain_frac,
                )
                specs.extend(
                    RunSpec(f"roundtrip_envelope:{case.key}", params.replace(seed=preset.seed + k))
                    for k in range(preset.envelope_samples)
                )
    return specs


__all__ = [
    "BIAXIAL_CASES",
    "BIAXIAL_FAMILIES",
    "BIAXIAL_ROUNDTRIP_STRAIN_SCALE",
    "Case",
    "DEFAULT_FAMILIES",
    "FAMILIES",
    "PLAN_OWNED",
    "POSTPEAK_CASES",
    "PREPEAK_CASES",
    "PRESETS",
    "ROUNDTRIP_CASES",
    "RunSpec",
    "SuitePreset",
    "family_rng",
    "plan_runs",
    "selected_families",
]
