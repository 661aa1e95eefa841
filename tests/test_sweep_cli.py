"""``mcepm sweep SPEC.toml``: runs, --list, a failing run (exit 1), --scheduler ADDRESS, errors."""

from __future__ import annotations

import json

import pytest

from mcepm.cli import main
from mcepm.sweep import read_index

SPEC = """
name = "cli test"
strain_unit = "eps_y"
seeds = [0, 1]

[base]
mesh.n = 8
loading.strain_max = 1.5

[grid]
material.phi_deg = [30.0, 65.0]
"""

FAILING_POINTS = """
[[list]]
output.probe_elements = []
[[list]]
output.probe_elements = [1000000]
"""


def write_spec(tmp_path, text=SPEC, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_sweep_list_and_rerun(tmp_path, capsys):
    spec = write_spec(tmp_path)
    assert main(["sweep", str(spec), "--scheduler", "inline", "--no-progress"]) == 0
    captured = capsys.readouterr()
    folder = tmp_path / "spec.sweep"
    assert (
        f"4 runs: 4 done (0 already done), 0 failed; index {folder / 'index.json'}" in captured.out
    )
    assert captured.err.count("[done]") == 4 and "phi_deg=30 seed=1" in captured.err
    index = json.loads((folder / "index.json").read_text())
    assert index["counts"]["done"] == 4
    assert json.loads(index["provenance"]["parameters"])["name"] == "cli test"
    assert len(list(folder.glob("run-*.h5"))) == 4
    assert main(["sweep", str(spec), "--list"]) == 0
    listed = capsys.readouterr().out
    assert listed.count("done ") == 4 and "4 runs in" in listed and "4 done" in listed
    assert main(["sweep", str(spec), "--scheduler", "inline", "--no-progress"]) == 0
    assert "4 done (4 already done)" in capsys.readouterr().out


def test_a_failing_run_gives_exit_status_1_and_is_listed(tmp_path, capsys):
    spec = write_spec(tmp_path, SPEC.replace("seeds = [0, 1]", "seeds = [0]") + FAILING_POINTS)
    out = tmp_path / "results"
    assert (
        main(["sweep", str(spec), "--out", str(out), "--scheduler", "inline", "--no-progress"]) == 1
    )
    captured = capsys.readouterr()
    assert "4 runs: 2 done" in captured.out and "2 failed" in captured.out
    assert "FAILED" in captured.out and "output.probe_elements must lie in" in captured.out
    assert sorted(e.status for e in read_index(out).values()) == [
        "done",
        "done",
        "failed",
        "failed",
    ]
    assert main(["sweep", str(spec), "--out", str(out), "--list"]) == 0
    assert capsys.readouterr().out.count("failed ") == 2


def test_an_existing_cluster_by_address(tmp_path, capsys):
    from dask.distributed import LocalCluster

    spec = write_spec(tmp_path, SPEC.replace("seeds = [0, 1]", "seeds = [2]"))
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", dashboard_address=":0"
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        assert (
            main(["sweep", str(spec), "--scheduler", cluster.scheduler_address, "--no-progress"])
            == 0
        )
    assert "2 runs: 2 done" in capsys.readouterr().out


@pytest.mark.parametrize(
    "text, extra, message",
    [
        ("[grid]\nmaterial.phi_deg = [95.0]\n", [], "material.phi_deg must lie in [0, 90)"),
        ("[grid]\nmaterial.friction = [1.0]\n", [], "allowed in [material]"),
        ("", ["--workers", "0"], "--workers must be >= 1"),
        ("", ["--workers", "2", "--scheduler", "inline"], "--workers sizes the local cluster"),
    ],
)
def test_invalid_input_is_one_clear_error(tmp_path, capsys, text, extra, message):
    spec = write_spec(tmp_path, text)
    assert main(["sweep", str(spec), *extra]) == 2
    error = capsys.readouterr().err
    assert message in error and "Traceback" not in error
    assert not (tmp_path / "spec.sweep").exists()


def test_sweep_is_a_registered_command(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["sweep", "--help"])
    assert exit_info.value.code == 0
    assert "--scheduler" in capsys.readouterr().out


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path, capsys):
    import dask

    spec = write_spec(tmp_path)
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        assert main(["sweep", str(spec), "--scheduler", "tcp://127.0.0.1:9", "--no-progress"]) == 2
    error = capsys.readouterr().err
    assert "cannot connect to the Dask scheduler 'tcp://127.0.0.1:9'" in error
    assert "Traceback" not in error
