"""``mcepm.infer``: the local friction angle and dilatancy of a granular solid from what an
experiment measures -- the residual friction angle ``phi_r`` and the angles theta_max (before
failure) and theta_sh (after it), or a known ``d`` or ``phi`` -- through the theory's
``s = sin(phi) + d`` (:func:`mcepm.theory.infer_friction`) and the model's calibration
``phi_r(phi, d)`` (:mod:`mcepm.validation.inverse`), in the geometry the measurement was made in.
``mcepm infer`` is this function on the command line.

Angles in degrees at this edge; standard errors in degrees (``phi_r_se`` may be 0: exact).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from mcepm.validation.inverse.calibration import PACKAGED_TABLES  # a light module

if TYPE_CHECKING:  # imported on use: ``import mcepm`` stays light
    from mcepm.theory.inverse import FrictionInference
    from mcepm.validation.inverse.local_inference import LocalInference

#: Geometries with a packaged calibration table
#: (:data:`mcepm.validation.inverse.calibration.PACKAGED_TABLES`): the biaxial sample (the
#: experiment's plane-strain biaxial test; the default for experimental data) and the periodic
#: cell (whose theta_sh carries the box's excess).
GEOMETRIES = tuple(sorted(PACKAGED_TABLES))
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


def _integer(name: str, value, least: int) -> int:
    """``value`` as an int ``>= least`` (numpy integers too), else ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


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
) -> dict:
    """The inputs as :func:`infer` uses them (angles and errors as floats, ``draws``/``seed`` as
    ints), or ValueError naming the first bad one (by ``name(parameter)``: the CLI passes its
    option names) and its allowed range; nothing is computed."""
    from mcepm.theory.arguments import phi_radians, require_finite
    from mcepm.theory.inverse import DILATANCY_RANGE, SE_RANGE_DEG, THETA_MAX_RANGE, THETA_SH_RANGE
    from mcepm.validation.inverse.local_inference import PHI_R_SE_MAX

    angles = theta_max is not None or theta_sh is not None
    if angles and (dilatancy is not None or phi is not None):
        raise ValueError(
            f"give the angles, or {name('dilatancy')}, or {name('phi')} (the angles already fix "
            "s = sin(phi) + d)"
        )
    if dilatancy is not None and phi is not None:
        raise ValueError(
            f"give {name('dilatancy')} or {name('phi')}, not both (either one, with phi_r, "
            "fixes the other)"
        )
    if not angles and dilatancy is None and phi is None:
        raise ValueError(
            f"phi_r alone leaves a curve of (phi, d): give {name('theta_max')}/"
            f"{name('theta_sh')}, {name('dilatancy')} or {name('phi')}"
        )
    if geometry not in GEOMETRIES:
        raise ValueError(f"{name('geometry')} must be one of {GEOMETRIES}, got {geometry!r}")
    checked: dict = {
        "geometry": geometry,
        "draws": _integer(name("draws"), draws, 1),
        "seed": _integer(name("seed"), seed, 0),
    }
    phi_radians(phi_r, name("phi_r"))
    checked["phi_r"] = float(phi_r)
    checked["phi"] = None
    if phi is not None:
        phi_radians(phi, name("phi"))
        checked["phi"] = float(phi)
    for key, value, (low, high) in (
        ("phi_r_se", phi_r_se, (0.0, PHI_R_SE_MAX)),
        ("theta_max_se", theta_max_se, SE_RANGE_DEG),
        ("theta_sh_se", theta_sh_se, SE_RANGE_DEG),
    ):  # ranges in which the arithmetic stays finite (1e300 overflowed, 1e-300 divided by 0)
        checked[key] = None
        if value is None and key == "phi_r_se":
            raise ValueError(f"{name(key)} must lie in [{low:g}, {high:g}] degrees, got None")
        if value is not None:
            number = require_finite(name(key), value)
            if not low <= number <= high:
                raise ValueError(
                    f"{name(key)} must lie in [{low:g}, {high:g}] degrees, got {value!r}"
                )
            checked[key] = number
    for key, value, (low, high) in (
        ("theta_max", theta_max, THETA_MAX_RANGE),
        ("theta_sh", theta_sh, THETA_SH_RANGE),
    ):  # the angles that some s = sin(phi) + d in [0, 2) gives
        checked[key] = None
        if value is None:
            if checked[f"{key}_se"] is not None:
                raise ValueError(f"{name(key + '_se')} given without {name(key)}")
            continue
        number = require_finite(name(key), value)
        if not low <= number < high:
            raise ValueError(
                f"{name(key)} must lie in [{low:g}, {high:g}) degrees (the angles that s = "
                f"sin(phi) + d in [0, 2) gives), got {value!r}"
            )
        if checked[f"{key}_se"] is None:
            raise ValueError(f"{name(key)} needs its standard error {name(key + '_se')}")
        checked[key] = number
    checked["dilatancy"] = None
    if dilatancy is not None:
        number = require_finite(name("dilatancy"), dilatancy)
        low, high = DILATANCY_RANGE
        if not low <= number < high:
            raise ValueError(
                f"{name('dilatancy')} must lie in [{low:g}, {high:g}) (s = sin(phi) + d < 2), "
                f"got {dilatancy!r}"
            )
        checked["dilatancy"] = number
    return checked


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
        Another calibration table (made by ``mcepm calibrate``); a table that records the
        geometry of its runs must be of ``geometry`` (ValueError otherwise), one that does not
        (made before 2026-12-25) is taken as ``geometry``'s.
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
    from mcepm.validation.inverse.calibration import (
        CalibrationTable,
        check_table_geometry,
        load_table,
    )
    from mcepm.validation.inverse.local_inference import infer_local

    inputs = check_inputs(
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
    if table is not None and not isinstance(table, (str, Path, CalibrationTable)):
        raise ValueError(
            f"table must be a path to a calibration table (JSON) or a CalibrationTable, got "
            f"{type(table).__name__}"
        )
    if isinstance(table, CalibrationTable):
        check_table_geometry(table, geometry)  # load_table checks the tables it reads
    else:
        table = load_table(None if table is None else Path(table), geometry=geometry)
    notes: list[str] = []
    theory = s = s_se = None
    if inputs["theta_max"] is not None or inputs["theta_sh"] is not None:
        theory = infer_friction(
            inputs["theta_max"],
            inputs["theta_sh"],
            theta_max_se=inputs["theta_max_se"],
            theta_sh_se=inputs["theta_sh_se"],
        )
        s, s_se = theory.s.value, theory.s.se
        notes += list(theory.notes)
    local = infer_local(
        inputs["phi_r"],
        inputs["phi_r_se"],
        table,
        np.random.default_rng(inputs["seed"]),
        s=s,
        s_se=s_se or 0.0,
        dilatancy=inputs["dilatancy"],
        phi_deg=inputs["phi"],
        n_draws=inputs["draws"],
    )
    notes += list(local.notes)
    return Inference(geometry, s, s_se, theory, local, tuple(notes), dict(table.provenance))


__all__ = ["DEFAULT_GEOMETRY", "GEOMETRIES", "Inference", "check_inputs", "infer"]
