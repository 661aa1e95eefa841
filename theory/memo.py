"""Derive once per process: a cache for the derivation's pure, argument-free checks.

Every step of the chain (:mod:`mcepm.theory.derivation`) and the symbolic tests call the same
``check_*`` functions; each one re-derives nothing that is already cached (the field builders are
``lru_cache``-d) but its own comparisons (exact zero tests, :mod:`mcepm.theory.trig_algebra`)
still cost tenths of a second each. :func:`derived_once` runs such a function once per process and
hands every caller its own copy of the result (a dict of check names to bools), so a caller that
modifies its copy cannot change what the next caller sees.
"""

from __future__ import annotations

import copy
import functools
from typing import Callable, TypeVar

Result = TypeVar("Result")


def derived_once(function: Callable[[], Result]) -> Callable[[], Result]:
    """Cache the result of the argument-free ``function``; every call returns a shallow copy of a
    dict or list result (tuples and sympy expressions are immutable and returned as they are).
    ``cache_clear()`` forgets it (tests)."""
    cached = functools.lru_cache(maxsize=None)(function)

    @functools.wraps(function)
    def wrapper() -> Result:
        result = cached()
        return copy.copy(result) if isinstance(result, (dict, list)) else result

    wrapper.cache_clear = cached.cache_clear  # type: ignore[attr-defined]
    return wrapper


__all__ = ["derived_once"]
