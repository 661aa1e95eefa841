"""Shared infrastructure of the toolkit: provenance records and atomic file output."""
from mcepm.common.atomic import atomic_output_path
from mcepm.common.provenance import provenance

__all__ = ["atomic_output_path", "provenance"]
