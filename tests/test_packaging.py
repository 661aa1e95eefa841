"""The distribution is installed as one ``mcepm`` package (its API in ``api/``) assembled from the
root folders."""

from __future__ import annotations

import importlib
import tomllib
from importlib.metadata import distribution
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_no_mcepm_folder_at_the_root_shadows_the_installed_package():
    assert not (ROOT / "mcepm").exists()


@pytest.mark.parametrize(
    "name",
    [
        "mcepm.theory",
        "mcepm.sim",
        "mcepm.validation",
        "mcepm.cli",
        "mcepm.paper_figs",
        "mcepm.sweep",
        "mcepm.sim.kernels",
        "mcepm.validation.observables",
        "mcepm.validation.suite",
        "mcepm.validation.inverse",
    ],
)
def test_subpackages_import_from_the_installed_distribution(name):
    module = importlib.import_module(name)
    assert module.__name__ == name


def _changelog_moves() -> list[tuple[str, str]]:
    """``(old, new)`` module paths of the layout table in CHANGELOG.md (``{a, b}`` expanded)."""
    import re

    moves = []
    for row in (ROOT / "CHANGELOG.md").read_text().splitlines():
        if not row.startswith("| `mcepm."):
            continue
        old_cell, new_cell = row.split("|")[1:3]
        old, new = re.search(r"`([^`]+)`", old_cell)[1], re.search(r"`([^`]+)`", new_cell)[1]
        if "{" in old:
            prefix, names = re.fullmatch(r"([\w.]+)\.\{(.+)\}", old).groups()
            for name in (part.strip() for part in names.split(",")):
                moves.append((f"{prefix}.{name}", new.replace("<same name>", name)))
        else:
            moves.append((old, new))
    return moves


def test_every_module_the_changelog_moved_is_at_its_new_path_only():
    moves = _changelog_moves()
    # 2026-12-24: 4 validation modules (ledger, analysis, test_acceptance, finite_size); before:
    # 20 observables, 11 suite (execute -> execution), 2 inverse, 7 sim
    assert len(moves) == 44
    later = dict(moves)
    for old, new in moves:
        while new in later:  # a module moved twice: its last path
            new = later[new]
        assert importlib.import_module(new).__name__ == new
        try:
            stale = importlib.import_module(old)
        except ModuleNotFoundError:
            continue
        # only a data folder of the same name may answer (validation/calibration/ holds the
        # calibration tables): a namespace package without code
        assert getattr(stale, "__file__", None) is None, f"{old} is still a module"


def test_the_former_modules_names_are_still_exported_by_their_packages():
    from mcepm.validation.observables import analyse_run, theta_sh_measurement
    from mcepm.validation.suite import run_suite

    assert callable(analyse_run) and callable(theta_sh_measurement) and callable(run_suite)


def test_the_packages_export_lazily_what_their_modules_define():
    """``mcepm.validation.suite`` exports exactly ``acceptance.__all__``; the observables' exports
    resolve to their modules; importing ``mcepm`` imports neither package's estimators."""
    import subprocess
    import sys

    from mcepm.validation import observables, suite
    from mcepm.validation.suite import acceptance

    assert sorted(suite.__all__) == sorted(acceptance.__all__)
    for name in observables.__all__:
        assert getattr(observables, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        suite.not_a_name  # noqa: B018
    loaded = subprocess.run(
        [sys.executable, "-c", "import sys, mcepm; print(' '.join(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert "mcepm.validation.suite.acceptance" not in loaded
    assert "mcepm.validation.observables.theta_sh" not in loaded


def test_installed_version_matches_pyproject():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert distribution("mcepm").version == declared


def test_the_register_of_known_deviations_ships_with_the_package():
    from importlib import resources

    assert resources.files("mcepm.validation").joinpath("expected.toml").is_file()


def test_the_top_level_package_is_the_notebook_api():
    import mcepm

    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert mcepm.__version__ == declared
    assert {"preset", "run", "load", "Run"} <= set(mcepm.__all__)
    assert callable(mcepm.run) and mcepm.Run.__module__ == "mcepm.runs"


def test_a_built_copy_records_the_commit_it_was_built_from(tmp_path):
    import subprocess
    import sys
    import zipfile

    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, text=True, capture_output=True)
    if commit.returncode != 0:
        pytest.skip("not a git checkout")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("mcepm-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        recorded = archive.read("mcepm/common/build_revision.txt").decode().strip()
    assert recorded.removesuffix("+dirty") == commit.stdout.strip()


def test_git_revision_prefers_the_checkout_then_the_recorded_build(monkeypatch):
    import importlib

    provenance = importlib.import_module("mcepm.common.provenance")  # the module, not the function
    monkeypatch.setattr(provenance, "_checkout_revision", lambda start: None)
    monkeypatch.setattr(provenance, "_recorded_revision", lambda: "0123abc")
    assert provenance.git_revision() == "0123abc"
    monkeypatch.setattr(provenance, "_recorded_revision", lambda: None)
    assert provenance.git_revision() == "unknown"
    monkeypatch.setattr(provenance, "_checkout_revision", lambda start: "fedcba9")
    assert provenance.git_revision() == "fedcba9"
