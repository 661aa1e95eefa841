"""The inverse problem of the paper's conclusion: local friction from macroscopic measurements.

* :mod:`mcepm.validation.inverse.calibration` -- the model's own map from local ``(phi, d)`` to the
  macroscopic residual envelope and angles (a calibration sweep, shipped as
  ``validation/calibration/*.json``).
* :mod:`mcepm.validation.inverse.local_inference` -- ``(phi, d)`` with intervals from measured
  ``theta_max``, ``theta_sh`` and ``phi_r``
  (:func:`~mcepm.validation.inverse.local_inference.infer_local`; CLI ``mcepm infer``).
"""
