"""The notebook API (``import mcepm``): presets by bare name, runs in memory or on disk with the
CLI's bits, run files loaded as typed runs, clear errors for bad names, paths and strains."""

from __future__ import annotations

import numpy as np
import pytest

import mcepm
from mcepm.sim.parameters import preset as sim_preset
from mcepm.sim.run_file import read_run
from mcepm.sim.simulation import run_simulation


def _small(**changes):
    """A run of a few seconds: n = 8, to 1.5 nominal eps_y (3.84 at p = 8) with two snapshots."""
    return mcepm.preset("quick", n=8, **changes).replace(
        loading__strain_max=5.8, output__snapshot_strains=(2.0, 4.0)
    )


def test_bare_names_are_the_section_parameters():
    assert mcepm.preset("quick", n=16, phi_deg=30, pressure=4.0, seed=3) == sim_preset(
        "quick", mesh__n=16, material__phi_deg=30, loading__pressure=4.0, seed=3
    )
    assert mcepm.preset("paper", "biaxial", aspect=3.0) == sim_preset(
        "paper", "biaxial", mesh__aspect=3.0
    )
    assert mcepm.preset(n=20, material__dilatancy=0.1).material.dilatancy == 0.1
    # every section's fields are bare names, the preparation's too
    assert mcepm.preset(stress_spread=0.2) == mcepm.preset(preparation__stress_spread=0.2)
    assert mcepm.PRESET_NAMES == ("quick", "paper", "biaxial_quick", "biaxial_paper")
    assert mcepm.preset("biaxial_quick", aspect=3.0) == sim_preset(
        "quick", "biaxial", mesh__aspect=3.0
    )


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: mcepm.preset("huge"), "preset must be one of"),
        (lambda: mcepm.preset("quick", "sphere"), "geometry must be one of"),
        (
            lambda: mcepm.preset("quick", friction=0.3),
            "unknown parameter 'friction'; allowed: seed,",
        ),
        (lambda: mcepm.preset("quick", pressure=-1.0), "pressure"),
        (
            lambda: mcepm.preset("quick", mesh__bogus=1),
            "unknown parameter 'mesh__bogus'; mesh has: n, lx, ly",
        ),
    ],
)
def test_bad_preset_arguments_name_themselves(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_a_run_in_memory_has_the_bits_of_the_cli_run_file(tmp_path):
    parameters = _small()
    in_memory = mcepm.run(parameters)
    stored = read_run(run_simulation(parameters, tmp_path / "cli.h5"))
    assert in_memory.path is None and set(in_memory.records) == set(stored.records)
    for name, values in stored.records.items():
        assert np.array_equal(in_memory.records[name], values), name
    assert in_memory.state.equal(stored.state)
    assert len(in_memory.snapshots) == 2
    for mine, theirs in zip(in_memory.snapshots, stored.snapshots, strict=True):
        assert mine["strain"] == theirs["strain"]
        assert all(np.array_equal(mine[k], theirs[k]) for k in theirs if k != "strain")
    for name in ("nodes", "triangles", "areas", "centroids"):
        assert np.array_equal(in_memory.mesh[name], stored.mesh[name])
    assert {"git_revision", "mcepm_version", "parameters", "seed"} <= set(in_memory.provenance)
    on_disk = mcepm.run(parameters, tmp_path / "api.h5")
    assert on_disk.path == tmp_path / "api.h5" and on_disk.provenance["status"] == "complete"
    assert np.array_equal(on_disk.records["sigma"], in_memory.records["sigma"])
    loaded = mcepm.load(tmp_path / "cli.h5")
    assert np.array_equal(loaded.stress_strain["sigma"], in_memory.stress_strain["sigma"])
    assert loaded.parameters == parameters


def test_views_shapes_and_read_only_records():
    run = mcepm.run(_small())
    curve, events = run.stress_strain, run.events
    rows = curve["strain"].shape[0]
    assert set(curve) == {"substep", "strain", "time", "sigma", "p", "sigma_xy", "n_active"}
    assert all(values.shape == (rows,) for values in curve.values())
    assert set(events) == {
        "event_substep",
        "event_strain",
        "event_element",
        "event_d_eps_p",
        "event_tension",
    }
    assert events["event_element"].max() < run.n_el == 128
    assert set(run.avalanches) == {"avalanche_substep", "avalanche_strain", "avalanche_element"}
    assert run.starts["start_element"].size >= run.avalanches["avalanche_element"].size
    with pytest.raises(ValueError):
        run.records["sigma"][0] = 1.0  # read-only: a notebook cannot corrupt a run by accident
    with pytest.raises(TypeError):
        run.records["sigma"] = np.zeros(rows)
    assert "in memory" in repr(run) and "128 elements" in repr(run)


def test_snapshot_by_strain_and_its_errors():
    run = mcepm.run(_small())
    np.testing.assert_array_equal(run.snapshot_strains, [2.0, 4.0])
    snapshot = run.snapshot(2.1)
    assert snapshot["strain"] == 2.0 and snapshot["stress"].shape == (3, run.n_el)
    assert run.snapshot(3.9)["strain"] == 4.0
    with pytest.raises(ValueError, match="no snapshot within 1 of strain 5.5"):
        run.snapshot(5.5)
    assert run.snapshot(5.5, tolerance=2.0)["strain"] == 4.0
    with pytest.raises(ValueError, match="strain must be finite"):
        run.snapshot(float("nan"))
    bare = mcepm.run(_small().replace(output__snapshot_strains=()))
    with pytest.raises(ValueError, match="no snapshots"):
        bare.snapshot(2.0)


def test_load_and_run_refuse_bad_paths_and_arguments(tmp_path):
    with pytest.raises(ValueError, match="missing.h5 does not exist"):
        mcepm.load(tmp_path / "missing.h5")
    with pytest.raises(ValueError, match="is a folder"):
        mcepm.load(tmp_path)
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    with pytest.raises(ValueError, match="junk.h5: not a readable HDF5 run file"):
        mcepm.load(junk)
    with pytest.raises(TypeError, match="mcepm.preset"):
        mcepm.run("quick")
    with pytest.raises(TypeError, match="path must be a str or a path, got int"):
        mcepm.load(123)
    with pytest.raises(TypeError, match="out must be None, a str or a path, got int"):
        mcepm.run(_small(), 123)
    with pytest.raises(ValueError, match="must be an .h5 file"):
        mcepm.run(_small(), tmp_path / "run.txt")


def test_analyse_runs_in_memory_or_on_disk_alike_and_typed(tmp_path):
    parameters = mcepm.preset("quick", n=16)
    runs = [
        mcepm.run(parameters.replace(seed=seed, loading__beta_deg=beta), tmp_path / f"run{seed}.h5")
        for seed, beta in ((0, 0.0), (1, 15.0))
    ]
    from_files = mcepm.analyse([tmp_path / "run0.h5", tmp_path / "run1.h5"], n_boot=50)
    in_memory = mcepm.analyse([mcepm.run(r.parameters) for r in runs], n_boot=50)
    assert [r.name for r in from_files.rows] == [r.name for r in in_memory.rows]
    for mine, theirs in zip(in_memory.rows, from_files.rows, strict=True):
        assert (mine.measured, mine.ci_low, mine.ci_high) == (
            theirs.measured,
            theirs.ci_low,
            theirs.ci_high,
        ), mine.name
    (case,) = from_files.cases  # one case: phi = 65, p = 8, n = 16, both loading angles pooled
    assert (case.phi_deg, case.pressure, case.n, case.runs) == (
        65.0,
        8.0,
        16,
        ("run0.h5", "run1.h5"),
    )
    assert case.theta_sh.name == "theta_sh_phi65_p8_n16" and case.theta_sh.theory == pytest.approx(
        58.47, abs=0.01
    )
    assert case.theta_max.name == "theta_max_phi65_p8_n16"
    assert case.rows[0] is case.theta_max and from_files.envelopes == ()  # one pressure only
    assert [s["run"] for s in from_files.summaries] == ["run0.h5", "run1.h5"]
    assert "theta_sh_phi65_p8_n16" in from_files.table()


def test_analyse_refuses_what_is_not_a_run(tmp_path):
    with pytest.raises(ValueError, match="at least one run"):
        mcepm.analyse([])
    with pytest.raises(ValueError, match="gone.h5 does not exist"):
        mcepm.analyse([tmp_path / "gone.h5"])
    with pytest.raises(TypeError, match="run files or mcepm.Run objects, got int"):
        mcepm.analyse([3])
    for changes, match in (
        ({"n_boot": 0}, "n_boot must be an integer >= 1, got 0"),
        ({"n_boot": 2.5}, "n_boot must be an integer >= 1, got 2.5"),
        ({"seed": -1}, "seed must be an integer >= 0, got -1"),
        ({"seed": "a"}, "seed must be an integer >= 0, got 'a'"),
    ):
        with pytest.raises(ValueError, match=match):
            mcepm.analyse([tmp_path / "gone.h5"], **changes)


def test_to_frame_names_its_optional_dependency():
    from mcepm.validation.suite.analysis import Analysis

    empty = Analysis((), (), ())
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pip install pandas"):
            empty.to_frame()
    else:
        assert len(empty.to_frame()) == 0


def test_validate_reports_rows_verdicts_and_the_cli_exit_status(tmp_path):
    report = mcepm.validate(
        "quick",
        only=["theta_sh_phi65"],
        n=16,
        samples=1,
        betas=[0],
        workdir=tmp_path / "runs",
        workers=1,
    )
    # one run gives no interval: INCONCLUSIVE where the register knows a FAIL (as the CLI says)
    assert report.verdicts["theta_sh_phi65"] == {"verdict": "INCONCLUSIVE", "expected": "FAIL"}
    assert report.exit_status == 1 and report.n_runs == 1 and report.errors == ()
    assert report.preset.n == 16 and report.preset.postpeak_betas == (0.0,)
    assert report.only == ("theta_sh_phi65",) and "theta_sh_phi65" in report.table()
    assert {"preset", "verdicts", "exit_status"} <= set(report.json_extra())
    assert [r.name for r in report.rows][0] == "theta_sh_phi65"


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"samples": 0}, "samples must be >= 1"),
        ({"seed": -2}, "seed must be >= 0"),
    ],
)
def test_validate_names_a_bad_knob_before_any_run(tmp_path, changes, match):
    with pytest.raises(ValueError, match=match):
        mcepm.validate("quick", workdir=tmp_path, **changes)
    with pytest.raises(ValueError, match="preset must be one of"):
        mcepm.validate("huge", workdir=tmp_path)
    with pytest.raises(ValueError, match="register .*nothing.toml does not exist"):
        mcepm.validate("quick", workdir=tmp_path, register=tmp_path / "nothing.toml")
    assert not any(tmp_path.iterdir())  # nothing was run
