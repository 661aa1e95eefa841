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
  (``far_field``), and the 1/n extrapolation of a size series (``extrapolation``). The package
  itself gathers the public names of the estimators.
* :mod:`mcepm.validation.suite` -- the acceptance table (``mcepm validate``): what it simulates
  (``plan``), the cached runs (``execution``) and the run ledger (``ledger``), its rows
  (``rows_angles``, ``rows_biaxial``, ``rows_consistency``, ``rows_inverse``, ``rows_material``),
  tolerances (``tolerances``), the table and its pass rule (``report``) and its rows read back
  (``tables``), the register of known deviations (``expected``, reading
  ``validation/expected.toml``), typed measurements over any set of runs (``analysis``,
  :func:`mcepm.analyse`, and the calibration of the inverse problem), the one-call form
  (``validate``, :func:`mcepm.validate`) and the suite as pytest tests (``test_acceptance.py``,
  ``pytest --pyargs mcepm.validation``).
* :mod:`mcepm.validation.inverse` -- the paper's closing inverse problem: the model's own
  calibration from local to macroscopic parameters (``calibration``) and local ``(phi, d)`` from
  measured angles and envelopes (``local_inference``, ``mcepm infer``).

Modules at this level
---------------------
* :mod:`~mcepm.validation.errors` and ``_checks`` -- exceptions and input checks shared by the
  sub-packages.

The rooms import downwards only: ``observables`` < ``inverse`` < ``suite`` (a test,
``tests/test_layout.py``, checks it). The research studies that use these estimators are not
here: they live in ``studies/`` at the checkout's root, outside the installed package.
"""
