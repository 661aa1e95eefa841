"""Bad files and paths end in one clear line before any work; unusable result files are moved
aside and recomputed, never reused and never a permanent failure."""

from __future__ import annotations

import os

import numpy as np
import pytest

from mcepm.cli import main
from mcepm.sim.parameters import RunParameters
from mcepm.sim.simulation import cached_run, parameters_hash

TINY = RunParameters().replace(mesh__n=8, loading__strain_max=2.0)


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("mcepm: error: ") and "\n" not in err and "Traceback" not in err, err
    return err


def test_a_missing_or_unreadable_config_file(tmp_path, capsys):
    assert (
        main(["run", "--config", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "r.h5")])
        == 2
    )
    line = _one_line(capsys)
    assert "config file" in line and "missing.toml does not exist" in line
    assert main(["run", "--config", str(tmp_path), "--out", str(tmp_path / "r.h5")]) == 2
    assert "is a folder" in _one_line(capsys)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    assert main(["run", "--config", str(binary), "--out", str(tmp_path / "r.h5")]) == 2
    assert "not valid TOML" in _one_line(capsys)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("mesh = 5\n", "[mesh] must be a table of parameters, got int 5"),
        ("[output]\nsnapshot_strains = 0.5\n", "output.snapshot_strains must be a list"),
        ('[output]\nprobe_elements = "3"\n', "output.probe_elements must be a list"),
        ("[mesh]\nn = 'eighty'\n", "mesh.n must be an integer >= 8, got 'eighty'"),
    ],
)
def test_a_config_value_of_the_wrong_kind_is_one_line_naming_it(tmp_path, capsys, text, fragment):
    config = tmp_path / "run.toml"
    config.write_text(text)
    assert main(["run", "--config", str(config), "--out", str(tmp_path / "r.h5"), "--quiet"]) == 2
    assert fragment in _one_line(capsys)
    assert not (tmp_path / "r.h5").exists()


def test_a_sequence_option_takes_any_sequence_and_refuses_a_number():
    import numpy as np

    from mcepm.sim.parameters import OutputParameters

    assert OutputParameters(snapshot_strains=np.array([2.0, 1.0])).snapshot_strains == (1.0, 2.0)
    assert OutputParameters(probe_elements=[3]).probe_elements == (3,)
    with pytest.raises(ValueError, match=r"output.snapshot_strains must be a list of values"):
        OutputParameters(snapshot_strains=np.float64(1.0))


def test_an_unwritable_output_is_refused_before_the_run(tmp_path, capsys, monkeypatch):
    from mcepm.sim import simulation

    def no_model(*args, **kwargs):
        raise AssertionError("the model was built before the output was checked")

    monkeypatch.setattr(simulation, "build_model", no_model)  # refused up front, no simulation
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    assert main(["run", "--n", "8", "--out", str(blocker / "sub" / "r.h5"), "--quiet"]) == 2
    line = _one_line(capsys)
    assert f"--out: {blocker} is a file, not a folder (in {blocker / 'sub'})" in line
    assert main(["run", "--n", "8", "--out", str(tmp_path), "--quiet"]) == 2
    assert "--out must be an .h5 file name" in _one_line(capsys)


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into a read-only folder")
def test_a_read_only_folder_is_refused(tmp_path, capsys):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        assert main(["run", "--n", "8", "--out", str(folder / "r.h5"), "--quiet"]) == 2
        assert "--out: cannot write" in _one_line(capsys)
    finally:
        folder.chmod(0o700)


@pytest.mark.parametrize("quiet", [["--quiet"], []])
def test_a_mesh_too_large_for_the_machine_is_refused_with_its_estimate(tmp_path, capsys, quiet):
    # without --quiet too: the refusal is the only line (no empty progress bar before it)
    assert main(["run", "--n", "100000", "--out", str(tmp_path / "r.h5"), *quiet]) == 2
    line = _one_line(capsys)
    assert "mesh.n = 100000" in line and "GiB" in line and "lower mesh.n" in line
    assert not (tmp_path / "r.h5").exists()


def test_a_negative_confinement_is_refused(tmp_path, capsys):
    assert main(["run", "--pressure", "-1", "--out", str(tmp_path / "r.h5"), "--quiet"]) == 2
    assert "loading.pressure must lie in [0, 1e+12]" in _one_line(capsys)


def test_a_preset_follows_the_pressure_it_is_run_at(tmp_path):
    from mcepm.sim.parameters import nominal_yield_strain
    from mcepm.sim.run_file import read_run

    out = tmp_path / "r.h5"
    assert main(["run", "--n", "8", "--pressure", "2", "--out", str(out), "--quiet"]) == 0
    parameters = read_run(out).parameters
    eps_y = nominal_yield_strain(parameters.material, parameters.loading)
    assert parameters.loading.strain_max == pytest.approx(3.0 * eps_y)


@pytest.mark.parametrize("damage", ["truncated", "foreign"])
def test_an_unusable_cached_run_is_moved_aside_and_recomputed(tmp_path, damage):
    first = cached_run(TINY, tmp_path)
    if damage == "truncated":
        data = first.read_bytes()
        first.write_bytes(data[: len(data) // 3])
    else:
        first.write_text("not a run file")
    with pytest.warns(UserWarning, match="moved to .*corrupt-.* and recomputed") as caught:
        again = cached_run(TINY, tmp_path)
    (message,) = [str(w.message) for w in caught]
    assert message.count(str(first)) == 1  # the file is named once, then why
    assert again == first
    from mcepm.sim.run_file import read_run

    assert read_run(again).complete
    moved = list(tmp_path.glob(f"run-{parameters_hash(TINY)}.h5.corrupt-*"))
    assert len(moved) == 1
    # the second call reuses the recomputed file without a warning
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cached_run(TINY, tmp_path) == first


def _damage_inside(path, damage: str) -> str:
    """Damage the HDF5 run file ``path`` in place, keeping it an openable HDF5 file; returns the
    fragment the reader's message must contain."""
    import h5py

    if damage == "header":  # overwrite the start of the /state group's object header
        with h5py.File(path, "r") as handle:
            address = h5py.h5o.get_info(handle["state"].id).addr
        with open(path, "r+b") as raw:
            raw.seek(address)
            raw.write(b"\xff" * 16)
        return "damaged"
    with h5py.File(path, "r+") as handle:
        if damage == "no_state":
            del handle["state"]
            return "no group /state"
        if damage == "no_parameters":
            del handle.attrs["parameters"]
            return "no attribute 'parameters'"
        if damage == "parameters_not_a_table":
            handle.attrs["parameters"] = "[1, 2]"
            return "run parameters must be a table of sections"
        handle.attrs["parameters"] = "{not json"
        return "stored parameters are not JSON"


@pytest.mark.parametrize(
    "damage", ["no_state", "no_parameters", "parameters_not_a_table", "bad_json", "header"]
)
def test_a_run_file_damaged_inside_is_one_clear_error_and_recomputed_in_a_cache(
    tmp_path, capsys, damage
):
    """An HDF5 file that opens but lacks a group or an attribute of the layout, or whose stored
    data cannot be decoded, is "not a run file" to every reader (ValueError naming it, one CLI
    line), and the cache moves it aside and recomputes it like a truncated one."""
    import mcepm
    from mcepm.sim.run_file import read_run

    first = cached_run(TINY, tmp_path)
    reference = read_run(first).records["sigma"]
    fragment = _damage_inside(first, damage)
    with pytest.raises(ValueError, match=fragment) as raised:
        mcepm.load(first)
    assert str(first) in str(raised.value) and "\n" not in str(raised.value)
    assert main(["analyze", str(first)]) == 2
    assert fragment in _one_line(capsys)
    assert main(["export", str(first), "--out", str(tmp_path / "o.vtu")]) == 2
    assert fragment in _one_line(capsys)
    assert not (tmp_path / "o.vtu").exists()
    with pytest.warns(UserWarning, match="moved to .*corrupt-.* and recomputed"):
        again = cached_run(TINY, tmp_path)
    assert np.array_equal(read_run(again).records["sigma"], reference)


def test_a_folder_or_a_missing_file_as_a_run_file_is_one_line(tmp_path, capsys):
    (tmp_path / "folder.h5").mkdir()
    for command in ("analyze", "export"):
        extra = ["--out", str(tmp_path / "o.vtu")] if command == "export" else []
        assert main([command, str(tmp_path / "folder.h5"), *extra]) == 2
        assert "folder.h5 is a folder, not a run file" in _one_line(capsys)
        assert main([command, str(tmp_path / "missing.h5"), *extra]) == 2
        assert "missing.h5 does not exist" in _one_line(capsys)


SPEC = 'preset = "quick"\nseeds = [0]\n[base]\nmesh.n = 8\nloading.strain_max = 0.1\n'


def _no_work(*args, **kwargs):
    raise AssertionError("the work started before the bad option was refused")


@pytest.mark.parametrize(
    "command, fragment",
    [
        (["validate", "--json", "{folder}"], "--json: {folder} is a folder; give a file name"),
        (["validate", "--json", "{afile}/v.json"], "--json: {afile} is a file, not a folder"),
        (["validate", "--workdir", "{afile}"], "--workdir: {afile} is a file, not a folder"),
        (["validate", "--workers", "0"], "--workers must be >= 1, got 0"),
        (["validate", "--betas", ","], "--betas must name at least one loading angle"),
        (["validate", "--only", ""], "only: name at least one row family"),
        (["analyze", "{run}", "--json", "{folder}"], "--json: {folder} is a folder"),
        (["analyze", "{run}", "--seed", "-1"], "--seed must be >= 0, got -1"),
        (["figures", "--out", "{afile}"], "--out: {afile} is a file, not a folder"),
        (["sweep", "{spec}", "--out", "{afile}"], "--out: {afile} is a file, not a folder"),
        (["calibrate", "{spec}", "--sweep", "{afile}", "--out", "{folder}/c.json"], "--sweep: "),
        (["calibrate", "{folder}", "--sweep", "{folder}", "--out", "c.json"], "is a folder"),
        (["sweep", "{binary}", "--list"], "binary.toml: not valid TOML (not UTF-8 text)"),
        (["validate", "--register", "{folder}"], "register {folder} is a folder, not a file"),
        (["infer", "--phi-r", "30", "--phi", "40", "--table", "{binary}"], "not UTF-8 text"),
    ],
)
def test_bad_options_are_refused_before_any_work(tmp_path, capsys, monkeypatch, command, fragment):
    """Every output location and option of the commands that run or analyse is checked first:
    one line, exit 2, and the work (runs, analysis, figures, sweep) never starts."""
    from mcepm.cli import analysis_commands
    from mcepm.paper_figs import data
    from mcepm.sweep import runner
    from mcepm.validation.suite import acceptance, analysis

    for module, name in (
        (acceptance, "run_suite"),
        (analysis, "analyse_runs"),
        (data, "ensure_runs"),
        (runner, "run_sweep"),
        (analysis_commands, "_complete_sweep"),
    ):
        monkeypatch.setattr(module, name, _no_work)
    (tmp_path / "afile").write_text("x")
    (tmp_path / "spec.toml").write_text(SPEC)
    (tmp_path / "binary.toml").write_bytes(b"\x89HDF\r\n\x1a\n\xff\xfe")
    names = {
        "folder": tmp_path,
        "afile": tmp_path / "afile",
        "spec": tmp_path / "spec.toml",
        "binary": tmp_path / "binary.toml",
        "run": tmp_path / "missing-but-never-read.h5",
    }
    arguments = [part.format(**names) for part in command]
    if command[0] == "validate" and "--workdir" not in command:
        arguments += ["--workdir", str(tmp_path / "runs")]
    assert main(arguments) == 2
    assert fragment.format(**names) in _one_line(capsys)
    assert not list(tmp_path.glob("*.json")) and not list(tmp_path.glob(".*probe*"))


def test_a_sweep_with_a_run_too_large_for_the_machine_is_refused_before_any_run(tmp_path):
    from mcepm.sweep import run_sweep

    huge = TINY.replace(mesh__n=100_000)
    with pytest.raises(ValueError, match="mesh.n = 100000 gives about"):
        run_sweep([TINY, huge], tmp_path, scheduler="inline", progress=False)
    assert not list(tmp_path.glob("run-*"))  # not even the small run was made


def test_a_truncated_run_in_a_sweep_folder_is_recomputed(tmp_path):
    from mcepm.sweep import run_sweep

    result = run_sweep([TINY], tmp_path, scheduler="inline", progress=False)
    (path,) = result.raise_for_failures().paths
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.warns(UserWarning, match="recomputed"):
        again = run_sweep([TINY], tmp_path, scheduler="inline", progress=False)
    assert again.raise_for_failures().paths == [path]
    assert list(tmp_path.glob("*.corrupt-*"))


def test_a_failed_write_is_one_line_naming_the_file(tmp_path, capsys, monkeypatch):
    import h5py

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device", str(args[0]))

    monkeypatch.setattr(h5py, "File", full_disk)
    out = tmp_path / "r.h5"
    assert main(["run", "--n", "8", "--strain-max", "0.5", "--out", str(out), "--quiet"]) == 1
    line = _one_line(capsys)
    assert "No space left on device" in line and "r.h5" in line
    assert not out.exists() and not list(tmp_path.glob(".r.*"))  # no temporary file left


def test_a_cut_short_checkpoint_is_moved_aside_and_the_run_starts_again(tmp_path):
    from mcepm.sim.run_file import read_run
    from mcepm.sim.simulation import checkpoint_path, run_simulation

    out = tmp_path / "r.h5"
    checkpoint_path(out).write_bytes(b"\x89HDF\r\n\x1a\n cut short")
    with pytest.warns(UserWarning, match="unreadable checkpoint moved to .*corrupt-") as caught:
        run_simulation(TINY, out, resume=True)
    (message,) = [str(w.message) for w in caught]
    assert message.count(str(checkpoint_path(out))) == 1
    assert read_run(out).complete
    (moved,) = tmp_path.glob("*.corrupt-*")
    assert moved.name.startswith(checkpoint_path(out).name)
    reference = run_simulation(TINY, tmp_path / "reference.h5")
    assert np.array_equal(read_run(out).records["sigma"], read_run(reference).records["sigma"])


def test_the_progress_callback_sees_the_final_state(tmp_path):
    """The run loop reports every 200 steps and once at the end, so a bar (or a notebook's
    callback) always ends at the run's last strain, short runs included."""
    from mcepm.sim.simulation import run_simulation

    seen = []
    run_simulation(TINY, tmp_path / "r.h5", progress=lambda state, recorder: seen.append(state))
    assert seen and seen[-1].strain == pytest.approx(TINY.loading.strain_max)
