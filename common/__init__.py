"""Shared infrastructure of the toolkit: provenance records, atomic file output, the run cache.

The names below are imported from their modules on first use (PEP 562), so that importing one
module of the package (``mcepm.common.atomic``) does not import the others -- except
``provenance``: the function has the name of its module, and importing that module (``from
mcepm.common.provenance import package_version``) would bind ``mcepm.common.provenance`` to the
module for good had the function not been bound first.
"""

from typing import TYPE_CHECKING

from mcepm.common.lazy import lazy_exports
from mcepm.common.provenance import provenance  # eager: see above (a stdlib-only module)

if TYPE_CHECKING:  # the names as type checkers and IDEs see them
    from mcepm.common.atomic import (
        atomic_hdf5,
        atomic_output_path,
        check_folder,
        check_writable,
        move_aside,
        remove_stale_temporaries,
        write_json,
    )
    from mcepm.common.cache import run_cache_dir

_EXPORTS = {
    "atomic_hdf5": "atomic",
    "atomic_output_path": "atomic",
    "check_folder": "atomic",
    "check_writable": "atomic",
    "move_aside": "atomic",
    "remove_stale_temporaries": "atomic",
    "write_json": "atomic",
    "run_cache_dir": "cache",
}
# ``mcepm.common.<module>`` works without importing the module first (as after the eager imports)
_SUBMODULES = ("atomic", "cache", "input_files", "lazy")
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, _SUBMODULES)

__all__ = [
    "atomic_hdf5",
    "atomic_output_path",
    "check_folder",
    "check_writable",
    "move_aside",
    "provenance",
    "remove_stale_temporaries",
    "run_cache_dir",
    "write_json",
]
