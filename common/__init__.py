"""Shared infrastructure of the toolkit: provenance records, atomic file output, the run cache."""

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
from mcepm.common.provenance import provenance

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
