"""``mcepm.infer``: the local friction angle and dilatancy of a granular solid from what an
experiment measures -- the residual friction angle ``phi_r`` and the angles theta_max (before
failure) and theta_sh (after it), or a known ``d`` or ``phi`` -- through the theory's
``s = sin(phi) + d`` (:func:`mcepm.theory.infer_friction`) and the model's calibration
``phi_r(phi, d)`` (:mod:`mcepm.validation.inverse`), in the geometry the measurement was made in.
``mcepm infer`` is this function on the command line.

Angles in degrees at this edge; standard errors in degrees (``phi_r_se`` may be 0: exact).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imported on use: ``import mcepm`` stays light
    from mcepm.theory.inverse import FrictionInference
    from mcepm.validation.inverse.local_inference import LocalInference

#: Geometries with a packaged calibration table
#: (:data:`mcepm.validation.inverse.calibration.PACKAGED_TABLES`): the biaxial sample (the
#: experiment's plane-strain biaxial test; the default for experimental data) and the periodic
#: cell (whose theta_sh carries the box's excess).
GEOMETRIES = ("biaxial", "periodic")
DEFAULT_GEOMETRY = "biaxial"


@dataclass(frozen=True)
class Inference:
    """What :func:`infer` found.

    ``s``, ``s_se``: ``sin(phi) + d`` from the angles (None without angles); ``theory``: the
    theory's inference from the angles (:class:`mcepm.theory.inverse.FrictionInference`, None
    without angles); ``local``: ``(phi, d)`` with 90 % Monte Carlo intervals
    (:class:`~mcepm.validation.inverse.local_inference.LocalInference`; ``phi_deg`` None when no
    point of the calibrated box fits); ``notes``: what the two steps noted; ``geometry`` and
    ``calibration`` (the table's provenance: spec, its SHA-256, the commit that reduced it)."""

    geometry: str
    s: float | None
    s_se: float | None
    theory: FrictionInference | None
    local: LocalInference
    notes: tuple[str, ...]
    calibration: dict

    @property
    def consistent(self) -> bool:
        """A solution in the calibrated box, and angles consistent with the theory (where
        given)."""
        return self.local.phi_deg is not None and not (
            self.theory is not None and self.theory.consistent is False
        )

    def as_dict(self) -> dict:
        """A JSON-ready dict."""
        return {
            "geometry": self.geometry,
            "theory": None if self.theory is None else self.theory.as_dict(),
            "local": self.local.as_dict(),
            "notes": list(self.notes),
            "consistent": self.consistent,
            "calibration_provenance": self.calibration,
        }


def check_inputs(
    *,
    phi_r: float,
    phi_r_se: float,
    theta_max: float | None,
    theta_max_se: float | None,
    theta_sh: float | None,
    theta_sh_se: float | None,
    dilatancy: float | None,
    phi: float | None,
    geometry: str,
    draws: int,
    seed: int,
    name: Callable[[str], str] = str,
) -> None:
    """ValueError naming the first bad input (by ``name(parameter)``: the CLI passes its option
    names) and its allowed range; nothing is computed."""
    from mcepm.theory.arguments import phi_radians, require_finite
    from mcepm.theory.inverse import SE_RANGE_DEG
    from mcepm.validation.inverse.local_inference import PHI_R_SE_MAX

    angles = theta_max is not None or theta_sh is not None
    if angles and (dilatancy is not None or phi is not None):
        raise ValueError(
            f"give the angles, or {name('dilatancy')}, or {name('phi')} (the angles already fix "
            "s = sin(phi) + d)"
        )
    if not angles and dilatancy is None and phi is None:
        raise ValueError(
            f"phi_r alone leaves a curve of (phi, d): give {name('theta_max')}/"
            f"{name('theta_sh')}, {name('dilatancy')} or {name('phi')}"
        )
    if geometry not in GEOMETRIES:
        raise ValueError(f"{name('geometry')} must be one of {GEOMETRIES}, got {geometry!r}")
    for key, count, least in (("draws", draws, 1), ("seed", seed, 0)):
        if isinstance(count, bool) or not isinstance(count, int) or count < least:
            raise ValueError(f"{name(key)} must be >= {least}, got {count!r}")
    phi_radians(phi_r, name("phi_r"))
    if phi is not None:
        phi_radians(phi, name("phi"))
    for key, value, (low, high) in (
        ("phi_r_se", phi_r_se, (0.0, PHI_R_SE_MAX)),
        ("theta_max_se", theta_max_se, SE_RANGE_DEG),
        ("theta_sh_se", theta_sh_se, SE_RANGE_DEG),
    ):  # ranges in which the arithmetic stays finite (1e300 overflowed, 1e-300 divided by 0)
        if value is not None and not low <= require_finite(name(key), value) <= high:
            raise ValueError(f"{name(key)} must lie in [{low:g}, {high:g}] degrees, got {value!r}")
    if dilatancy is not None:
        require_finite(name("dilatancy"), dilatancy)


def infer(
    phi_r: float,
    *,
    phi_r_se: float = 0.0,
    theta_max: float | None = None,
    theta_max_se: float | None = None,
    theta_sh: float | None = None,
    theta_sh_se: float | None = None,
    dilatancy: float | None = None,
    phi: float | None = None,
    geometry: str = DEFAULT_GEOMETRY,
    table=None,
    draws: int = 2000,
    seed: int = 0,
) -> Inference:
    """Local ``(phi, d)`` from a measured residual friction angle and the angles (or a known
    ``d`` or ``phi``), as ``mcepm infer`` prints it.

    Parameters
    ----------
    phi_r, phi_r_se : float
        Measured residual (macroscopic) friction angle and its standard error, degrees.
    theta_max, theta_max_se, theta_sh, theta_sh_se : float, optional
        Measured angles from the extension axis and their standard errors, degrees: they fix
        ``s = sin(phi) + d`` (eq:thetaMaxDilt, eq:thetaSHDilt).
    dilatancy, phi : float, optional
        Instead of the angles: a known dilatancy (infer ``phi``) or local friction angle in
        degrees (infer ``d``).
    geometry : {"biaxial", "periodic"}
        The geometry of the measurement, which picks the packaged calibration table: the biaxial
        sample (default: the experiment's plane-strain test) or the periodic cell.
    table : path or CalibrationTable, optional
        Another calibration table (made by ``mcepm calibrate``); then ``geometry`` only labels
        the result.
    draws, seed : int
        Monte Carlo draws over the inputs' and the table's errors, and its seed
        (``numpy.random.default_rng(seed)``).

    Returns
    -------
    Inference
        ``.local.phi_deg``, ``.local.dilatancy`` with ``.local.phi_ci``, ``.local.dilatancy_ci``;
        ``.consistent``; ``.as_dict()``.

    Raises
    ------
    ValueError
        An input out of range, both the angles and a known ``d``/``phi``, neither, or an unknown
        geometry -- each naming the parameter -- or an unreadable table.
    """
    import numpy as np

    from mcepm.theory import infer_friction
    from mcepm.validation.inverse.calibration import CalibrationTable, load_table
    from mcepm.validation.inverse.local_inference import infer_local

    check_inputs(
        phi_r=phi_r,
        phi_r_se=phi_r_se,
        theta_max=theta_max,
        theta_max_se=theta_max_se,
        theta_sh=theta_sh,
        theta_sh_se=theta_sh_se,
        dilatancy=dilatancy,
        phi=phi,
        geometry=geometry,
        draws=draws,
        seed=seed,
    )
    if not isinstance(table, CalibrationTable):
        table = load_table(None if table is None else Path(table), geometry=geometry)
    notes: list[str] = []
    theory = s = s_se = None
    if theta_max is not None or theta_sh is not None:
        theory = infer_friction(
            theta_max, theta_sh, theta_max_se=theta_max_se, theta_sh_se=theta_sh_se
        )
        s, s_se = theory.s.value, theory.s.se
        notes += list(theory.notes)
    local = infer_local(
        phi_r,
        phi_r_se,
        table,
        np.random.default_rng(seed),
        s=s,
        s_se=s_se or 0.0,
        dilatancy=dilatancy,
        phi_deg=phi,
        n_draws=draws,
    )
    notes += list(local.notes)
    return Inference(geometry, s, s_se, theory, local, tuple(notes), dict(table.provenance))


__all__ = ["DEFAULT_GEOMETRY", "GEOMETRIES", "Inference", "check_inputs", "infer"]
