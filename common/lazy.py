"""Names a package exports from its modules, imported on first use (PEP 562).

A package that gathers the public names of its modules (``mcepm.validation.observables``,
``mcepm.validation.suite``) would otherwise import all of them, and everything they import, as
soon as any one of its modules is imported -- ``import mcepm`` included. Type checkers see such
names as ``object`` unless the package also imports them under ``if typing.TYPE_CHECKING:`` (as
``mcepm``, ``mcepm.common`` and ``mcepm.theory`` do); the toolkit's own modules import from the
modules that define them.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Collection, Mapping


def lazy_exports(
    package: str, exports: Mapping[str, str], submodules: Collection[str] = ()
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``: ``exports`` maps each exported name to the
    module of the package (relative name) that defines or gathers it; ``submodules`` names the
    package's modules that ``package.<name>`` imports on first use (attributes that an eager
    ``__init__`` bound as a side effect of its imports). An exported name must not be the name of
    a module of the package: importing that module would bind the name to the module."""

    def __getattr__(name: str) -> object:
        module = exports.get(name)
        if module is not None:
            return getattr(importlib.import_module(f"{package}.{module}"), name)
        if name in submodules:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(exports) | set(submodules) | set(globals_of(package)))

    return __getattr__, __dir__


def globals_of(package: str) -> list[str]:
    """The names already bound in ``package`` (its submodules imported so far included)."""
    return list(vars(importlib.import_module(package)))


def lazy_module_exports(
    package: str, module: str
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` exporting ``module``'s ``__all__`` (the package's
    own ``__all__`` included), the module imported on the first such name: its ``__all__`` is the
    one list of the names."""

    def source():
        return importlib.import_module(f"{package}.{module}")

    def __getattr__(name: str) -> object:
        if name == "__all__":
            return list(source().__all__)
        exported = source()
        if name in exported.__all__:
            return getattr(exported, name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(source().__all__) | set(globals_of(package)))

    return __getattr__, __dir__
