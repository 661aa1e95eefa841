"""Measure what the theory predicts: the paper's observables from run files, and the suite.

Sub-packages
------------
* :mod:`mcepm.validation.observables` -- the paper's observables from runs: activity
  (``activity``), rasterisation (``density``), ``S(r)`` and ``C(r, d_eps)`` maps (``correlation``,
  ``two_time``, ``window`` for samples with edges), angular profiles and peak fits (``angular``,
  ``peak_fit``), estimator biases (``bias``), bootstrap intervals (``bootstrap``, ``estimates``),
  the per-run reduction (``run_analysis``, ``biaxial_analysis``), the angle estimators
  (``theta_max``, ``theta_sh``, ``band_flow``, ``consistency``), the stress-strain summary and
  the failure envelope (``stress_strain``, ``envelope``), the FEM single-inclusion check
  (``far_field``), and typed measurements over any set of runs (``analysis``,
  :func:`mcepm.analyse`). The package itself gathers the public names of the estimators.
* :mod:`mcepm.validation.suite` -- the acceptance table (``mcepm validate``): what it simulates
  (``plan``), the cached runs (``execute``), its rows (``rows_angles``, ``rows_biaxial``,
  ``rows_consistency``, ``rows_inverse``, ``rows_material``), tolerances (``tolerances``), the
  table and its pass rule (``report``), the register of known deviations (``expected``, reading
  ``validation/expected.toml``) and the one-call form (``validate``, :func:`mcepm.validate`).
* :mod:`mcepm.validation.inverse` -- the paper's closing inverse problem: the model's own
  calibration from local to macroscopic parameters (``calibration``) and local ``(phi, d)`` from
  measured angles and envelopes (``local_inference``, ``mcepm infer``).

Modules at this level
---------------------
* :mod:`~mcepm.validation.finite_size` and :mod:`~mcepm.validation.backend_comparison` -- the
  pre-registered readings of the studies in ``validation/studies/`` (they sit next to the studies
  they read; their ``python -m`` commands are quoted in the studies' documents).
* :mod:`~mcepm.validation.errors` and ``_checks`` -- exceptions and input checks shared by the
  sub-packages.
* ``test_acceptance.py`` -- the suite as pytest tests (``pytest --pyargs mcepm.validation``).
"""
