"""The response-column cache is sized to the machine, refused when it cannot fit, and recorded."""

from __future__ import annotations

import pytest

from mcepm.sim.memory import AUTO_FRACTION, available_memory_bytes, column_cache_bytes
from mcepm.sim.parameters import RunParameters

MB = 2**20


def test_the_machine_reports_its_available_memory():
    available = available_memory_bytes()
    assert available is None or available > 64 * MB


def test_automatic_size_holds_every_column_when_they_fit():
    assert column_cache_bytes(None, MB, 100, available=10_000 * MB) == 100 * MB


def test_automatic_size_is_a_share_of_the_available_memory_otherwise():
    size = column_cache_bytes(None, MB, 100_000, available=1000 * MB)
    assert size == int(AUTO_FRACTION * 1000) * MB  # whole columns only


def test_a_request_is_capped_at_every_column_and_refused_beyond_the_machine():
    assert column_cache_bytes(64.0, MB, 10, available=1000 * MB) == 10 * MB
    assert column_cache_bytes(5.5, MB, 10, available=1000 * MB) == 5 * MB
    with pytest.raises(ValueError) as error:
        column_cache_bytes(4096.0, MB, 10_000, available=1000 * MB)
    message = str(error.value)
    assert "dynamics.cache_megabytes = 4096" in message and "1000 MB" in message
    assert "leave it unset" in message


def test_build_model_refuses_a_cache_larger_than_the_machine(monkeypatch):
    from mcepm.sim import memory
    from mcepm.sim.model import build_model

    # n = 32: the model needs about 10 MB, all its columns 50 MB; the machine "has" 32 MB
    monkeypatch.setattr(memory, "available_memory_bytes", lambda: 32 * MB)
    parameters = RunParameters().replace(mesh__n=32, dynamics__cache_megabytes=1024.0)
    with pytest.raises(ValueError, match="dynamics.cache_megabytes = 1024"):
        build_model(parameters)
    model = build_model(parameters.replace(dynamics__cache_megabytes=None))
    assert model.response.max_columns * model.response.column_bytes <= AUTO_FRACTION * 32 * MB
    with pytest.raises(ValueError, match="mesh.n = 64 gives about 8,192 elements"):
        build_model(parameters.replace(mesh__n=64))  # 40 MB of model


def test_the_run_file_records_its_cache(tmp_path):
    from mcepm.sim.run_file import read_run
    from mcepm.sim.simulation import run_simulation

    parameters = RunParameters().replace(
        mesh__n=8, loading__strain_max=1.0, dynamics__cache_megabytes=0.1
    )
    run = read_run(run_simulation(parameters, tmp_path / "run.h5"))
    column = 2 * 3 * 128 * 4
    assert run.attributes["cache_columns"] == int(0.1 * MB) // column
    assert run.attributes["cache_bytes"] == run.attributes["cache_columns"] * column
