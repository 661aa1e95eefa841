"""The acceptance suite as pytest tests: one test per row of ``mcepm validate --preset quick``.

Collected from the source tree (``testpaths`` holds ``validation``) and from an installed package
(``python -m pytest --pyargs mcepm.validation``).

* Cheap rows run in the default test run: the FEM single-inclusion far field (one n = 80
  factorisation, 16 solves, ~2 s) and ``theta_max_phi65`` (8 pre-peak runs at n = 32, ~30 s on
  2 cores).
* Every other row of the quick preset is marked ``validation`` and runs only when asked for:
  ``MCEPM_VALIDATION=1 python -m pytest validation`` or ``python -m pytest -m validation
  validation`` (minutes; the runs are cached in ``$MCEPM_VALIDATION_WORKDIR`` when it is set).
  ``mcepm validate --preset quick`` prints the same rows as a table.

Each check row must have the verdict the register of known deviations
(``validation/expected.toml``, :mod:`mcepm.validation.suite.expected`) gives it for the quick
preset: PASS unless listed. A listed row that has its registered verdict is an ``xfail`` with the
register's reason; any other verdict fails the test (strict, as pytest's strict xfail): an
unexpected FAIL or INCONCLUSIVE, and an unexpected PASS of a listed row. Rows without a criterion
are checked for being measured.
"""

from __future__ import annotations

import os

import pytest

from mcepm.validation.suite import run_suite
from mcepm.validation.suite.expected import load_register
from mcepm.validation.suite.report import ROW_KEYS

REGISTER = load_register()

CHEAP_FAMILIES = ("far_field", "theta_max_phi65")
CHEAP_ROWS = (
    tuple(f"far_field_{c}_{r}h" for c in ("pressure", "shear") for r in (8, 12, 16))
    + tuple(f"far_field_dilation_shear_{r}h" for r in (8, 12, 16))
    + ("theta_max_phi65",)
)

#: The rows required of the quick preset (the other families' checks).
HEAVY_ROWS = (
    "theta_max_phi30",
    "theta_max_phi0",
    "theta_max_phi65_dilatancy0.2",
    "theta_sh_phi65",
    "theta_sh_phi65_dilatancy0.2",
    "theta_sh_phi30",
    "phi_r",
    "c_r",
    "theta_mc",
    "sigma_y_p8",
    "peak_strain_p8",
)


def _workdir(tmp_path_factory, name: str):
    return os.environ.get("MCEPM_VALIDATION_WORKDIR") or tmp_path_factory.mktemp(name)


def _heavy_requested(config) -> bool:
    markexpr = getattr(config.option, "markexpr", "") or ""
    return os.environ.get("MCEPM_VALIDATION") == "1" or (
        "validation" in markexpr and "not validation" not in markexpr
    )


def _check(row) -> None:
    assert set(ROW_KEYS) <= set(row.as_dict())
    if not row.check:
        assert row.measured is not None, f"{row.name}: not measured ({row.note})"
        return
    expected = REGISTER.expected(row, "quick")
    known = REGISTER.deviation(row.name, "quick")
    description = (
        f"{row.name}: {row.verdict}, measured {row.measured} "
        f"[{row.ci_low}, {row.ci_high}] vs theory {row.theory} +- {row.tolerance}; "
        f"{row.note}"
    )
    assert row.verdict == expected, f"expected {expected} (validation/expected.toml); {description}"
    if known is not None:
        pytest.xfail(f"known {known.verdict}: {known.reason} ({known.study}); {description}")


@pytest.fixture(scope="module")
def cheap(tmp_path_factory):
    return run_suite(
        "quick",
        _workdir(tmp_path_factory, "validate-cheap"),
        workers=2,
        only=CHEAP_FAMILIES,
        log=lambda message: None,
    )


@pytest.fixture(scope="module")
def quick(request, tmp_path_factory):
    if not _heavy_requested(request.config):
        pytest.skip("heavy validation rows: set MCEPM_VALIDATION=1 or select -m validation")
    return run_suite("quick", _workdir(tmp_path_factory, "validate"), workers=2)


def test_cheap_rows_are_produced_without_run_errors(cheap):
    assert not cheap.errors
    assert {row.name for row in cheap.rows} >= set(CHEAP_ROWS)


@pytest.mark.parametrize("name", CHEAP_ROWS)
def test_cheap_row(cheap, name):
    _check(next(row for row in cheap.rows if row.name == name))


@pytest.mark.validation
def test_quick_preset_produces_every_required_row(quick):
    assert not quick.errors
    assert {row.name for row in quick.rows} >= set(CHEAP_ROWS + HEAVY_ROWS)


@pytest.mark.validation
@pytest.mark.parametrize("name", HEAVY_ROWS)
def test_quick_row(quick, name):
    _check(next(row for row in quick.rows if row.name == name))
