"""Measure what the theory predicts: the paper's observables from run files, and the suite.

Modules
-------
* :mod:`~mcepm.validation.activity` -- per-element activity of a run (event starts in strain
  windows/bins, plastic elements at a sub-step), conventions of strains and yield strains.
* :mod:`~mcepm.validation.density` -- Voronoi (nearest-centroid) rasterisation onto a grid.
* :mod:`~mcepm.validation.correlation` -- ``S(r)``, ``C(r, d_eps)`` maps (FFT), averaging, cropping.
* :mod:`~mcepm.validation.angular` -- loading-frame angular profiles and harmonic angle fits.
* :mod:`~mcepm.validation.peak_fit` -- one/two wrapped-Gaussian fits of profiles.
* :mod:`~mcepm.validation.bias` -- estimator biases on ideal Eshelby lobes.
* :mod:`~mcepm.validation.bootstrap` -- bootstrap intervals over realisations (stratified).
* :mod:`~mcepm.validation.stress_strain` -- peak, yield strain, residual strength.
* :mod:`~mcepm.validation.envelope` -- Mohr-Coulomb envelope fit, ``phi_r``, ``c_r``, ``theta_MC``.
* :mod:`~mcepm.validation.far_field` -- FEM single-inclusion far field vs the exact theory.
* :mod:`~mcepm.validation.observables` -- entry point of the paper's observables (definitions):
  :mod:`~mcepm.validation.run_analysis` (per-run reduction), :mod:`~mcepm.validation.two_time`
  (C(r, d_eps) and first-generation maps), :mod:`~mcepm.validation.theta_max`,
  :mod:`~mcepm.validation.theta_sh`, :mod:`~mcepm.validation.estimates` (bootstrap over runs).
* :mod:`~mcepm.validation.report` -- table rows, pass/fail/inconclusive rule, text and JSON.
* :mod:`~mcepm.validation.suite` -- the acceptance table (``mcepm validate``):
  :mod:`~mcepm.validation.plan` (cases, presets, run plans), :mod:`~mcepm.validation.execute`
  (cached runs in worker processes), :mod:`~mcepm.validation.rows_angles`,
  :mod:`~mcepm.validation.rows_material`, :mod:`~mcepm.validation.tolerances`.
* ``test_acceptance.py`` -- the suite as pytest tests (``pytest --pyargs mcepm.validation``).
"""
