"""The acceptance suite (``mcepm validate``): what it simulates, its rows, and their verdicts.

Modules: :mod:`~mcepm.validation.suite.plan` (cases, presets, run plans),
:mod:`~mcepm.validation.suite.execution` (cached runs on the Dask sweep runner, reduced in the
workers), the rows (:mod:`~mcepm.validation.suite.rows_angles`,
:mod:`~mcepm.validation.suite.rows_biaxial`, :mod:`~mcepm.validation.suite.rows_consistency`,
:mod:`~mcepm.validation.suite.rows_inverse`, :mod:`~mcepm.validation.suite.rows_material`),
:mod:`~mcepm.validation.suite.tolerances`, :mod:`~mcepm.validation.suite.report` (rows, the pass
rule, text and JSON), :mod:`~mcepm.validation.suite.expected` (the register of known deviations,
``validation/expected.toml``), :mod:`~mcepm.validation.suite.acceptance` (:func:`run_suite`: the
table of a preset) and :mod:`~mcepm.validation.suite.validate` (:func:`mcepm.validate`).

The package exports the public names of :mod:`~mcepm.validation.suite.acceptance` (``run_suite``,
``plan_runs``, ``PRESETS``, ...), each imported on first use: importing one module of the suite
does not import the others.
"""

from mcepm.common.lazy import lazy_module_exports

__getattr__, __dir__ = lazy_module_exports(__name__, "acceptance")
