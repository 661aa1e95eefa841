"""The layout's rules (``docs/layout.md``): the installed package's rooms import downwards only,
no installed module imports a study, the studies are one folder each with a plan, and the
installed distribution carries no study code."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The installed package's source folders and their package names (pyproject.toml's package-dir).
FOLDERS = {
    "api": "mcepm",
    "common": "mcepm.common",
    "theory": "mcepm.theory",
    "sim": "mcepm.sim",
    "sweep": "mcepm.sweep",
    "validation": "mcepm.validation",
    "paper_figs": "mcepm.paper_figs",
    "cli": "mcepm.cli",
}

#: The rooms from the bottom up: a module may import its own room and the rooms below it.
#: ``validation`` is the package's own modules (errors, input checks) under its three rooms.
ROOMS = (
    "common",
    "theory",
    "sim",
    "sweep",
    "validation",
    "validation.observables",
    "validation.inverse",
    "validation.suite",
    "paper_figs",
    "api",
    "cli",
)


def _room(module: str) -> str | None:
    """The room of an ``mcepm`` module name (None for other packages)."""
    parts = module.split(".")
    if parts[0] != "mcepm":
        return None
    if len(parts) == 1 or parts[1] not in {p.split(".")[-1] for p in FOLDERS.values()}:
        return "api"  # mcepm itself and its API modules (mcepm.runs, mcepm.presets, ...)
    if (
        parts[1] == "validation"
        and len(parts) > 2
        and parts[2] in {"observables", "inverse", "suite"}
    ):
        return f"validation.{parts[2]}"
    return parts[1]


def _modules():
    """``(path, module name, room)`` of every module of the installed package's folders."""
    for folder, package in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            name = ".".join([package, *(p for p in parts if p != "__init__")])
            yield path, name, _room(name)


def _imports(path: Path):
    """``(line, imported module)`` of every absolute import in ``path``, in functions too."""
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name


def test_every_room_is_ranked():
    assert {room for _, _, room in _modules()} <= set(ROOMS)


def test_the_rooms_import_downwards_only():
    rank = {room: k for k, room in enumerate(ROOMS)}
    upwards = [
        f"{path.relative_to(ROOT)}:{line} ({room}) imports {target} ({_room(target)})"
        for path, _, room in _modules()
        for line, target in _imports(path)
        if _room(target) is not None and rank[_room(target)] > rank[room]
    ]
    assert not upwards, "imports from a lower room to a higher one:\n" + "\n".join(upwards)


def test_no_installed_module_imports_a_study():
    found = [
        f"{path.relative_to(ROOT)}:{line} imports {target}"
        for path, _, _ in _modules()
        for line, target in _imports(path)
        if target == "studies" or target.startswith("studies.")
    ]
    assert not found, "\n".join(found)


def test_validation_holds_no_study_script():
    """What is left at ``validation/``'s top level is the package and its shared checks."""
    top = sorted(p.name for p in (ROOT / "validation").glob("*.py"))
    assert top == ["__init__.py", "_checks.py", "errors.py"]


def _study_folders() -> list[Path]:
    return sorted(
        p
        for p in (ROOT / "studies").iterdir()
        if p.is_dir() and p.name not in {"shared", "__pycache__"}
    )


def test_each_study_is_a_folder_with_its_plan_and_its_script_names_it():
    folders = _study_folders()
    assert len(folders) >= 15
    for folder in folders:
        assert (folder / "plan.md").is_file(), f"{folder.name} has no plan.md"
        script = folder / "run.py"
        if script.is_file():
            doc = ast.get_docstring(ast.parse(script.read_text())) or ""
            assert f"studies/{folder.name}/plan.md" in doc, f"{script} does not name its plan"
            assert f"python -m studies.{folder.name}.run" in doc


def test_the_studies_index_lists_every_study():
    index = (ROOT / "studies" / "README.md").read_text()
    missing = [f.name for f in _study_folders() if f"[`{f.name}`]({f.name}/plan.md)" not in index]
    assert not missing, f"studies/README.md does not list {missing}"


def test_the_studies_folder_itself_holds_no_code_but_its_package_marker():
    """Installed as the data package ``mcepm.study_tables``, ``studies/`` ships its top-level
    modules: there must be none but ``__init__.py`` (the scripts are sub-folders, not listed)."""
    assert sorted(p.name for p in (ROOT / "studies").glob("*.py")) == ["__init__.py"]


def test_the_installed_distribution_carries_no_study_code():
    """Where ``mcepm`` is installed from a wheel (as CI does), its ``study_tables`` folder holds
    data and its package marker, no study script."""
    import mcepm

    installed = Path(mcepm.__file__).resolve().parent / "study_tables"
    if not installed.is_dir():
        pytest.skip("an editable install maps mcepm.study_tables onto the checkout's studies/")
    code = sorted(str(p.relative_to(installed)) for p in installed.rglob("*.py"))
    assert code == ["__init__.py"]
    assert (installed / "finite_size_theta_sh" / "final_report.json").is_file()
    assert not list(installed.rglob("plan.md")) and not list(installed.rglob("ledger*"))
