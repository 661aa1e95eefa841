"""The paper's observables from run files: C(r, d_eps) -> theta_max, S(r) -> theta_sh, persistence.

Per-run reduction (:func:`analyse_run`) turns one :class:`mcepm.sim.run_file.RunFile` into a
:class:`RunAnalysis`: correlation maps on a regular grid (box frame) plus the stress-strain summary.
Estimators over many runs (:func:`theta_max_measurement`, :func:`theta_sh_measurement`) average
those maps per loading angle ``beta``, reduce them in the *loading frame* and bootstrap over runs
(stratified by ``beta`` when every ``beta`` has at least two runs).

Activity and strains
--------------------
Activity is the event starts of :mod:`mcepm.validation.observables.activity` (each plastic event
once, at the strain of its avalanche; tension events included unless ``exclude_tension``). ``eps_y``
is the measured ``sigma_peak / (2 mu)`` of each run; windows are given in units of it (``*_frac``).

Two-time correlation C(r, d_eps) (paper Sec. 4.3)
-------------------------------------------------
The strain axis of a run is cut into bins of width ``w = bin_width_frac * eps_y`` (default
``5e-4``, the paper's smallest ``d_eps``) covering the window ``[window_frac] * eps_y``;
``rho_k`` is the activity density of bin ``k``. For a lag of ``m`` bins,

    C(r, m w) = (1 / N) sum_k rho_{k+m}(r' + r) rho_k(r')      (mean over r' and the N bins k)

with ``k`` over the bins of the window (empty bins included: the paper's strain average). The
quasistatic protocol puts all events of an avalanche at one strain, so lag 0 ("d_eps < w") holds
the pairs of events of the same avalanche -- the correlation of an event with those it triggers --
while lags >= 1 correlate different avalanches. ``connected`` maps subtract each field's mean
first. Lag ``r`` points from the early event to the late one.

theta_max estimators (all on the beta-averaged, loading-frame reduction):

* ``far_field`` (compared with the theory): harmonic ``kmax = 2`` fit of the connected map with
  ``radial_power = 2`` on ``4 h <= r < L/4`` (every radius weighs alike for an ``r^-2`` field);
  points of the per-beta average maps are pooled in the loading frame.
* ``far_field_gauss``: Gaussian fit on (0, 90) deg of the symmetrised, ``r^2``-weighted profile on
  the same annulus.
* ``paper``: the paper's estimator, Gaussian fit of the raw (not connected) map's profile on
  ``h <= r < L/16``, no radial weight.
* ``first_generation`` (diagnostic): the same harmonic fit of the *trigger -> first generation*
  map, ``(1 / N_aval) sum_a rho_trigger(a) * rho_first(a)`` over the avalanches triggered in the
  window, where ``rho_first`` holds the events that start in the avalanche's first sub-step (set
  off by the trigger alone, before any other element relaxed). It isolates the response to one
  transformation -- what the theory describes -- from the later, collective part of an avalanche
  that the pair correlation of all its events also contains.

One-time correlation S(r) and theta_sh (paper Sec. 4.1)
-------------------------------------------------------
For each window centre ``eps_c`` (units of ``eps_y``) the activity of ``[eps_c - width/2,
eps_c + width/2)`` is rasterised and ``S(r)`` computed (connected). ``S(theta)`` is the
loading-frame annulus mean on ``3 h <= r < L/4`` (72 bins of 2.5 deg, no radial weight: a band's
ridge does not decay), averaged over beta, **mirror-symmetrised**
(``(S(theta) + S(180 - theta)) / 2``: the loading is symmetric under ``y -> -y`` in its frame,
while one run in a periodic box usually grows one band family only) and fitted with two Gaussians
on 45-135 deg; ``theta_sh`` is the mirror-pair angle. The reported ``theta_sh`` pools the windows
with ``eps_c >= late_min_frac``; the per-window values give ``theta_sh(eps)``.

Persistence (is the band permanent?)
------------------------------------
Pearson correlation of the activity densities of two consecutive late windows
``[eps_end - 2 D, eps_end - D)`` and ``[eps_end - D, eps_end)`` (``D = 0.5 eps_y``), each smoothed
by a periodic Gaussian of standard deviation ``h``. Uncorrelated activity gives ~0; activity that
stays in the same band for ``D`` gives a large positive value.

Modules
-------
:mod:`~mcepm.validation.observables.run_analysis` (per-run reduction, settings),
:mod:`~mcepm.validation.observables.two_time` (C and first-generation maps),
:mod:`~mcepm.validation.observables.theta_max`,
:mod:`~mcepm.validation.observables.theta_sh`, :mod:`~mcepm.validation.observables.estimates`
(result type, bootstrap). This package is the public entry point: it exports their public names,
each imported on first use.
"""

from mcepm.common.lazy import lazy_exports

_EXPORTS = {
    "AngleMeasurement": "estimates",
    "mean_with_ci": "estimates",
    "AnalysisSettings": "run_analysis",
    "RunAnalysis": "run_analysis",
    "analyse_run": "run_analysis",
    "theta_max_measurement": "theta_max",
    "average_structure_map": "theta_sh",
    "structure_profile": "theta_sh",
    "theta_sh_measurement": "theta_sh",
    "theta_sh_versus_strain": "theta_sh",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
