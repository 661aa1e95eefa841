"""Inputs whose arithmetic would overflow or underflow are refused with their allowed range, before
any work: the standard errors and intervals of the measured angles (``mcepm theory infer``,
``mcepm infer``, :func:`mcepm.theory.infer_friction`), the standard errors of the local inference,
the theory's dilatancy and the confining pressure of a run.

Until 2026-12-24 (c893ec7) ``--theta-max-se 1e300`` ended in an ``OverflowError`` traceback and
``1e-300`` in a ``ZeroDivisionError`` (the weights ``1 / se^2``), ``--phi-r-se 1e300`` in an
overflow warning, ``--dilatancy 1e308`` in a note printing a 300-digit number and ``--pressure
1e50`` in "volumetric eigenstrain increment on a deviatoric-only StressResponse"."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcepm.cli import main
from mcepm.theory import infer_friction


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("mcepm: error: ") and "\n" not in err and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("se", ["1e300", "1e-300", "1e-10", "91"])
@pytest.mark.parametrize("command", ["theory infer", "infer --phi-r 40"])
def test_an_angle_standard_error_outside_its_range_is_one_line(capsys, command, se):
    angles = ["--theta-max", "51.6", "--theta-max-se", se, "--theta-sh", "58.7"]
    angles += ["--theta-sh-se", "1.5"]
    assert main([*command.split(), *angles]) == 2
    assert f"--theta-max-se must lie in [1e-09, 90] degrees, got {float(se)!r}" in _one_line(capsys)


@pytest.mark.parametrize(
    "arguments, fragment",
    [
        (
            ["theory", "infer", "--theta-max", "52", "--theta-max-interval", "50", "1e308"],
            "--theta-max-interval must be 3.29e-09 to 296 degrees wide",
        ),
        (
            ["theory", "infer", "--theta-max", "52", "--theta-max-interval", "-1e308", "1e308"],
            "--theta-max-interval must be",
        ),
        (
            ["theory", "infer", "--theta-sh", "59", "--theta-sh-se", "1", "--dilatancy", "1e308"],
            "--dilatancy must lie in [0, 2)",
        ),
        (
            ["infer", "--phi-r", "40", "--phi-r-se", "1e300", "--phi", "40"],
            "--phi-r-se must lie in [0, 90] degrees, got 1e+300",
        ),
        (
            ["run", "--pressure", "1e50", "--out", "{out}", "--quiet"],
            "loading.pressure must lie in [0, 1e+12], got 1e+50",
        ),
        (
            ["run", "--pressure", "-1e3", "--out", "{out}", "--quiet"],  # a number, not an option
            "loading.pressure must lie in [0, 1e+12], got -1000.0",
        ),
    ],
)
def test_siblings_out_of_range_are_one_line(tmp_path, capsys, arguments, fragment):
    arguments = [a.format(out=tmp_path / "r.h5") for a in arguments]
    assert main(arguments) == 2
    assert fragment in _one_line(capsys)
    assert not (tmp_path / "r.h5").exists()


def test_the_api_names_the_ranges_and_takes_their_ends():
    low, high = 1e-9, 90.0  # mcepm.theory.inverse.SE_RANGE_DEG
    for se in (1e300, 1e-300, math.inf, 0.0):
        with pytest.raises(ValueError, match=r"theta_max_se must lie in \[1e-09, 90\] degrees"):
            infer_friction(52.0, theta_max_se=se)
    for se in (low, high):  # the ends are finite arithmetic
        result = infer_friction(52.0, 59.0, theta_max_se=se, theta_sh_se=se)
        assert all(math.isfinite(v) for v in (result.s.value, result.s.se, *result.s.interval))
    with pytest.raises(ValueError, match=r"dilatancy must lie in \[0, 2\)"):
        infer_friction(theta_sh=59.0, theta_sh_se=1.0, dilatancy=1e308)


def test_the_local_inference_refuses_standard_errors_that_say_nothing():
    from mcepm.validation.inverse.calibration import load_table
    from mcepm.validation.inverse.local_inference import infer_local

    table, rng = load_table(), np.random.default_rng(0)
    with pytest.raises(ValueError, match=r"phi_r_se must lie in \[0, 90\], got 1e\+300"):
        infer_local(40.0, 1e300, table, rng, phi_deg=40.0)
    with pytest.raises(ValueError, match=r"s_se must lie in \[0, 100\], got 1e\+300"):
        infer_local(40.0, 0.5, table, rng, s=1.0, s_se=1e300)
