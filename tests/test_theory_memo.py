"""derived_once: one evaluation per process, and no caller can change what the next one sees."""

from __future__ import annotations

from mcepm.theory.memo import derived_once


def test_the_function_runs_once_and_callers_get_their_own_copy():
    calls = []

    @derived_once
    def checks():
        calls.append(1)
        return {"holds": True}

    first = checks()
    first["holds"] = False  # a careless caller
    assert checks() == {"holds": True} and len(calls) == 1
    checks.cache_clear()
    assert checks() == {"holds": True} and len(calls) == 2


def test_immutable_results_are_returned_as_they_are():
    marker = (1, 2)

    @derived_once
    def pair():
        return marker

    assert pair() is marker and pair.__name__ == "pair"


def test_every_check_of_the_chain_is_derived_once():
    from mcepm.theory import (
        angles,
        derivation,
        eshelby_fourier,
        far_field,
        fourier_inverse,
        inverse,
        misaligned_band,
        oseen,
        slip_line,
        yield_function,
    )

    modules = (
        angles,
        eshelby_fourier,
        far_field,
        fourier_inverse,
        inverse,
        misaligned_band,
        oseen,
        slip_line,
        yield_function,
    )
    checks = [
        getattr(m, name)
        for m in modules
        for name in dir(m)
        if name.startswith("check_") and getattr(getattr(m, name), "__module__", None) == m.__name__
    ]
    assert len(checks) == len(modules)
    assert all(hasattr(check, "cache_clear") for check in checks)
    assert hasattr(derivation.derivation_chain, "cache_clear")
