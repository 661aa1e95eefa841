"""The full quick preset of ``mcepm validate`` (minutes): skipped unless ``MCEPM_VALIDATION=1``.

Run with ``MCEPM_VALIDATION=1 python -m pytest -q tests/test_validation_suite_heavy.py`` (or
``mcepm validate --preset quick``). The run files are cached in ``$MCEPM_VALIDATION_WORKDIR``
(default: a pytest temporary folder, i.e. simulated afresh).
"""

from __future__ import annotations

import os

import pytest

from mcepm.validation.report import ROW_KEYS
from mcepm.validation.suite import run_suite

pytestmark = [
    pytest.mark.validation,
    pytest.mark.skipif(os.environ.get("MCEPM_VALIDATION") != "1",
                       reason="heavy validation run: set MCEPM_VALIDATION=1"),
]

REQUIRED = (
    "far_field_pressure_8h", "far_field_shear_12h", "theta_max_phi65", "theta_max_phi30",
    "theta_max_phi0", "theta_max_phi65_dilatancy0.2", "theta_sh_phi65", "phi_r", "c_r",
    "theta_mc", "sigma_y_p8", "theta_sh_phi65_dilatancy0.2",
)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    workdir = os.environ.get("MCEPM_VALIDATION_WORKDIR") or tmp_path_factory.mktemp("validate")
    return run_suite("quick", workdir, workers=2)


def test_quick_preset_produces_every_required_row(quick):
    names = [row.name for row in quick.rows]
    assert not quick.errors
    for name in REQUIRED:
        assert name in names
    for row in quick.rows:
        assert set(ROW_KEYS) <= set(row.as_dict())


def test_no_check_of_the_quick_preset_fails(quick):
    failed = [(r.name, r.measured, r.note) for r in quick.rows if r.passed is False]
    assert not failed
