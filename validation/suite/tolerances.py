"""Tolerances of the acceptance suite and the paper's values it is shown next to.

Fixed before any result was looked at; the reason is next to each constant. A check passes iff
the estimate lies in ``[theory + bias_low - tol, theory + bias_high + tol]``
(:func:`mcepm.validation.suite.report.check_within`).
"""

#: Ring amplitude of the FEM single-inclusion field vs the exact far field (ratio, theory 1).
#: The P1 solution's errors at r >= 8h are the source element's finite size and shape (higher
#: multipoles, relative size ~(h/r)^2 <= 1.6% at 8h) and the piecewise-constant sampling of a field
#: varying on the scale r, averaged over hundreds of elements per ring; 3% is twice that bound (the
#: same criterion as tests/test_sim_elasticity.py).
FAR_FIELD_TOLERANCE = 0.03

#: theta_max (degrees): the acceptance criterion's +-2 deg is the statistical allowance. The
#: systematic part is the known bias of the harmonic kmax = 2 estimator on an Eshelby lobe,
#: bracketed by the two ideal shapes (signed lobe: 0; positive part: -3.3 deg at phi = 65, -2.2 deg
#: at phi = 30, 0 at phi = 0), computed for each row on its own grid and annulus by
#: :func:`mcepm.validation.observables.bias.lobe_bias` and added as [bias_low, bias_high].
THETA_MAX_TOLERANCE_DEG = 2.0

#: theta_sh (degrees): the acceptance criterion's +-3 deg (statistics and the beta-average of
#: box-quantised band directions). The two-Gaussian fit itself is unbiased on synthetic bands to
#: < 0.3 deg (tests/test_validation_bands.py; on the biaxial window's annulus [3 h, 0.45) at N = 80:
#: <= 0.07 deg for straight bands up to 3 h wide, +0.06 deg at the width matched to the real
#: profiles, studies/theta_sh_estimator_bias/plan.md), so no bias bracket is added.
THETA_SH_TOLERANCE_DEG = 3.0

#: Paired-angle consistency (``angle_consistency_*``, since 3b47ca3): ``R = cos 2theta_sh /
#: cos 2theta_max`` against 2. Fixed by rule, before the rows were computed (the component angles
#: of the quick preset were already in validation/RESULTS.md; the rule has no free parameter): the
#: statistical allowance is the theta rows' own, THETA_MAX_TOLERANCE_DEG and
#: THETA_SH_TOLERANCE_DEG, propagated to first order through R at the theory point of the case and
#: added in quadrature (the two estimates come from different windows of the runs); the known bias
#: is the theta_max estimator's lobe-bias bracket propagated the same way (theta_sh's estimator has
#: none). See :func:`angle_consistency_tolerance`.
ANGLE_CONSISTENCY_THEORY = 2.0


def angle_consistency_tolerance(
    phi_deg: float,
    dilatancy: float,
    theta_max_bias_deg: tuple,
) -> tuple[float, float, float]:
    """``(tolerance, bias_low, bias_high)`` of ``R`` at the case ``(phi_deg, dilatancy)``, with
    ``theta_max_bias_deg = (low, high)`` the theta_max estimator's bias bracket (degrees).

    With ``s = sin(phi) + d``, ``c_max = -s/4``, ``c_sh = -s/2``:
    ``dR/dtheta_max = 2 c_sh sin 2theta_max / c_max^2`` and ``dR/dtheta_sh = -2 sin 2theta_sh /
    c_max`` (per radian). Raises ValueError where ``s <= 0`` (``theta_max = 45 deg``: no ratio).
    """
    import math

    s = math.sin(math.radians(phi_deg)) + dilatancy
    if not s > 0.0:
        raise ValueError(f"s = sin(phi) + d must be > 0 for a cosine ratio, got {s:g}")
    c_max, c_sh = -s / 4.0, -s / 2.0
    sin_max, sin_sh = math.sqrt(1.0 - c_max**2), math.sqrt(1.0 - c_sh**2)
    d_theta_max = 2.0 * c_sh * sin_max / c_max**2
    d_theta_sh = -2.0 * sin_sh / c_max
    tolerance = math.hypot(
        d_theta_max * math.radians(THETA_MAX_TOLERANCE_DEG),
        d_theta_sh * math.radians(THETA_SH_TOLERANCE_DEG),
    )
    shifts = [d_theta_max * math.radians(b) for b in theta_max_bias_deg]
    return tolerance, min(shifts) + 0.0, max(shifts) + 0.0  # + 0.0: no signed zeros


#: Inverse round trip (``inverse_roundtrip_*``, since 2e5c4c5), fixed before any of its runs: the
#: row passes iff the true local phi lies inside the inferred phi's 90 % interval and the true d
#: inside the inferred d's (``mcepm infer``'s Monte Carlo intervals, which carry the angles' and
#: phi_r's bootstrap errors and the calibration table's own); fail otherwise, and also when no (phi,
#: d) of the calibrated box reproduces the measurements (the truth lies inside the box, so the
#: inversion has then missed it); inconclusive only when a measurement or its interval is missing.
#: No further allowance: the intervals are the statistical part, and a bias of the angles
#: (theta_sh's known excess at large phi in the periodic cell) is what the row is there to show.
ROUNDTRIP_LEVEL = 0.9


#: Biaxial rows (``theta_sh_biaxial_*``, ``theta_max_biaxial_phi65``), fixed on 2026-12-18 (11956b9)
#: before any biaxial angle was computed: the same allowances as the periodic rows. theta_sh: +-3
#: deg, the statistics of a handful of samples (no box quantisation here, but several bands of both
#: orientations per sample, and reflections at frictionless platens); theta_max: +-2 deg plus the
#: harmonic estimator's lobe-bias bracket on the window's own grid and annulus.
THETA_SH_BIAXIAL_TOLERANCE_DEG = THETA_SH_TOLERANCE_DEG
THETA_MAX_BIAXIAL_TOLERANCE_DEG = THETA_MAX_TOLERANCE_DEG


#: A late-activity persistence (Pearson correlation of two consecutive 0.5 eps_y windows) whose
#: 90% interval lies above this value is called a permanent band: a third of the variance of the
#: late activity map is then shared across windows, where uncorrelated activity gives ~0. It is a
#: description, not a check (the paper reports permanent bands without a number).
PERSISTENCE_THRESHOLD = 0.3

#: The paper's values (Karimi & Barrat): theta_max fit "centred around 52 deg" (Fig. 5b);
#: theta_sh lines at 59 deg in Fig. 3c and "theta_MC = 65 deg off from theta_sh by about 6 deg";
#: phi_r = 40 deg, c_r = 0.5 c, theta_MC = 65 deg (Sec. 4.2); sigma_y ~ 8 c at p = 8 and a peak
#: "around eps ~ eps_y" (Sec. 4).
PAPER = {
    "theta_max_phi65": 52.0,
    "theta_sh_phi65": 59.0,
    "phi_r": 40.0,
    "c_r": 0.5,
    "theta_mc": 65.0,
    "sigma_y_p8": 8.0,
    "peak_strain_p8": 1.0,
}


__all__ = [
    "ANGLE_CONSISTENCY_THEORY",
    "ROUNDTRIP_LEVEL",
    "angle_consistency_tolerance",
    "FAR_FIELD_TOLERANCE",
    "PAPER",
    "PERSISTENCE_THRESHOLD",
    "THETA_MAX_BIAXIAL_TOLERANCE_DEG",
    "THETA_MAX_TOLERANCE_DEG",
    "THETA_SH_BIAXIAL_TOLERANCE_DEG",
    "THETA_SH_TOLERANCE_DEG",
]
