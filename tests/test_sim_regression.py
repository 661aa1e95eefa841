"""Bit-level regression of whole small runs against the code before the kernels (no theory here);
the two biaxial cases against the code of 9a13f2f (``biaxial_source`` in the data file).

Refactors of ``sim/`` that are meant to keep every trajectory (kernels, in-place state, caches)
must reproduce these digests exactly. Floating-point results depend on the numerical libraries,
so the bit-level check runs only with the library versions the digests were made with (recorded
next to them, with their source, in ``tests/data/sim_regression.json``); with other versions it is
skipped and says so. The second check runs on every install: the same runs' records against the
stored ones (``tests/data/sim_regression_records.npz``), integer and boolean records exactly,
floating-point records to a relative 1e-10 of each record's largest value (a change of the
solver's rounding moved them by at most 1.5e-14 and no discrete record; a changed trajectory moves
them by O(1) and changes the event lists). If a change is *meant* to alter trajectories, bump
``MODEL_REVISION`` in ``sim/simulation.py`` and regenerate both, stating the new source.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from mcepm.sim.parameters import MeshParameters, RunParameters, preset
from mcepm.sim.simulation import run_simulation

DATA = json.loads((Path(__file__).parent / "data" / "sim_regression.json").read_text())
RECORDS = np.load(Path(__file__).parent / "data" / DATA["records_file"])
#: Relative tolerance on the floating-point records when the libraries may differ (module
#: docstring).
RECORDS_RTOL = 1e-10

CASES = {
    "quasistatic_n12": RunParameters(mesh=MeshParameters(n=12), seed=3).replace(
        loading__strain_max=6.0
    ),
    "overdamped_n10": RunParameters(mesh=MeshParameters(n=10), seed=1).replace(
        loading__strain_max=3.0, dynamics__protocol="overdamped"
    ),
    "dilatant_n12": RunParameters(mesh=MeshParameters(n=12), seed=5).replace(
        loading__strain_max=6.0, material__dilatancy=0.2, material__phi_deg=30.0
    ),
    # the biaxial sample (through its peak: the quick preset's strain), both platen modes, with
    # the preparation they were recorded with (the default stress spread 1.0; the presets' biaxial
    # samples have BIAXIAL_STRESS_SPREAD since 2026-12-25)
    "biaxial_n8": preset(
        "quick", geometry="biaxial", mesh__n=8, seed=2, preparation__stress_spread=1.0
    ),
    "biaxial_rough_n8": preset(
        "quick",
        geometry="biaxial",
        mesh__n=8,
        seed=4,
        loading__platens="rough",
        preparation__stress_spread=1.0,
    ),
}


def run_digest(path: Path) -> str:
    """SHA-256 over name, dtype and bytes of every dataset of ``records`` and ``state``."""
    digest = hashlib.sha256()
    with h5py.File(path, "r") as handle:
        for group in ("records", "state"):
            for name in sorted(handle[group]):
                item = handle[group][name]
                if isinstance(item, h5py.Dataset):
                    array = np.ascontiguousarray(item[()])
                    digest.update(name.encode())
                    digest.update(str(array.dtype).encode())
                    digest.update(array.tobytes())
    return digest.hexdigest()


def _versions_differ() -> list[str]:
    return [
        f"{name} {importlib.metadata.version(name)} (digests made with {version})"
        for name, version in DATA["libraries"].items()
        if importlib.metadata.version(name) != version
    ]


def test_the_cases_are_the_recorded_ones():
    assert set(CASES) == set(DATA["digests"])


@pytest.mark.parametrize("case", sorted(CASES))
def test_small_runs_reproduce_the_recorded_trajectories_bit_for_bit(case, tmp_path):
    differ = _versions_differ()
    if differ:
        pytest.skip("numerical libraries differ from the regression data's: " + ", ".join(differ))
    path = tmp_path / f"{case}.h5"
    run_simulation(CASES[case], path)
    assert run_digest(path) == DATA["digests"][case]


@pytest.mark.parametrize("case", sorted(CASES))
def test_small_runs_reproduce_the_recorded_records_on_any_install(case, tmp_path):
    path = tmp_path / f"{case}.h5"
    run_simulation(CASES[case], path)
    stored = {
        key.split("/", 1)[1]: RECORDS[key] for key in RECORDS.files if key.startswith(f"{case}/")
    }
    with h5py.File(path, "r") as handle:
        assert set(handle["records"]) == set(stored)
        for name, expected in stored.items():
            got = handle["records"][name][()]
            assert got.shape == expected.shape, name
            if expected.dtype.kind == "f":
                scale = max(float(np.abs(expected).max()), np.finfo(float).tiny)
                assert np.abs(got - expected).max() <= RECORDS_RTOL * scale, name
            else:
                assert np.array_equal(got, expected), name
