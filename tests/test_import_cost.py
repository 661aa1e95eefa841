"""``import mcepm`` stays cheap: the light packages do not load the simulation, and the names of
the lazy packages (``mcepm``, ``mcepm.common``, ``mcepm.theory``) still resolve.

Every check runs in a fresh interpreter: this one has imported whatever the other tests needed.
"""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

HEAVY = ("mcepm.sim", "numba", "skfem")
"""Module prefixes that the light packages must not load: the simulation and its compiled and
finite-element libraries (about 300 modules and most of a second)."""


def _fresh(code: str, cwd: Path) -> str:
    """Standard output of ``code`` run by a fresh interpreter (failing loudly if it fails)."""
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def _loaded_by(statement: str, cwd: Path) -> list[str]:
    """The modules that ``statement`` adds to ``sys.modules`` in a fresh interpreter."""
    code = (
        "import json, sys\n"
        "before = set(sys.modules)\n"
        f"{statement}\n"
        "print(json.dumps(sorted(set(sys.modules) - before)))\n"
    )
    return json.loads(_fresh(code, cwd))


@pytest.mark.parametrize(
    "statement",
    [
        "import mcepm",
        "import mcepm.theory",
        "import mcepm.theory.angles",
        "import mcepm.common",
        "import mcepm.common.atomic",
    ],
)
def test_the_light_packages_do_not_load_the_simulation(statement, tmp_path):
    loaded = _loaded_by(statement, tmp_path)
    heavy = [n for n in loaded if any(n == p or n.startswith(f"{p}.") for p in HEAVY)]
    assert not heavy, (
        f"{statement!r} loads {len(heavy)} modules of {', '.join(HEAVY)} "
        f"({len(loaded)} modules in all): {', '.join(heavy[:20])}"
        + (f" and {len(heavy) - 20} more" if len(heavy) > 20 else "")
    )


def test_import_mcepm_theory_does_not_load_sympy(tmp_path):
    loaded = _loaded_by("import mcepm.theory, mcepm.theory.arguments", tmp_path)
    assert "sympy" not in loaded, f"{len(loaded)} modules loaded, sympy among them"


def test_the_api_names_resolve_after_a_lazy_access(tmp_path):
    """Each name of ``mcepm.__all__`` is the object its module defines; the submodules that the
    eager imports used to bind are attributes without an import; unknown names are refused.
    (This and the next test pass on the eager ``__init__`` files too: nothing they saw is lost.)"""
    code = """
import json, importlib, mcepm
defined_in = {
    "analyse": "mcepm.analyses", "PRESET_NAMES": "mcepm.presets", "preset": "mcepm.presets",
    "Run": "mcepm.runs", "load": "mcepm.runs", "run": "mcepm.runs",
    "Report": "mcepm.validation.suite.validate", "validate": "mcepm.validation.suite.validate",
    "infer": "mcepm.inference",
}
same = {name: getattr(mcepm, name) is getattr(importlib.import_module(module), name)
        for name, module in defined_in.items()}
# the attributes that the eager imports bound before 2026-12-24 (commit c893ec7)
submodules = {name: getattr(mcepm, name).__name__
              for name in ("analyses", "presets", "runs", "common", "sim", "validation")}
try:
    mcepm.not_a_name
    refused = None
except AttributeError as error:
    refused = str(error)
from mcepm import preset, run, load, Run
print(json.dumps({
    "all": sorted(mcepm.__all__), "same": same, "submodules": submodules, "refused": refused,
    "version": mcepm.__version__, "dir": dir(mcepm),
    "quick": preset("quick", n=8).mesh.n, "callable": [callable(run), callable(load)],
    "run_module": Run.__module__,
}))
"""
    result = json.loads(_fresh(code, tmp_path))
    assert result["all"] == sorted(
        ["PRESET_NAMES", "Report", "Run", "__version__", "analyse", "load", "preset", "run"]
        + ["validate", "infer"]
    )
    assert all(result["same"].values()), result["same"]
    assert result["submodules"] == {name: f"mcepm.{name}" for name in result["submodules"]}
    assert result["refused"] == "module 'mcepm' has no attribute 'not_a_name'"
    assert result["version"] and set(result["all"]) <= set(result["dir"])
    assert result["quick"] == 8 and result["callable"] == [True, True]
    assert result["run_module"] == "mcepm.runs"


def test_the_theory_and_common_names_resolve_after_a_lazy_access(tmp_path):
    code = """
import json, mcepm.theory as theory, mcepm.common as common
from mcepm.theory import angles, far_field_numeric, inverse
from mcepm.common import atomic, cache
import mcepm.common.provenance  # the module: must not replace the function of the same name
from mcepm.common import provenance
print(json.dumps({
    "theory": [theory.theta_sh is angles.theta_sh, theory.theta_max is angles.theta_max,
               theory.theta_mc is angles.theta_mc,
               theory.eshelby_far_field is far_field_numeric.eshelby_far_field,
               theory.yield_perturbation is far_field_numeric.yield_perturbation,
               theory.infer_friction is inverse.infer_friction],
    "theta_sh": theory.theta_sh(30.0),
    "common": [common.atomic_output_path is atomic.atomic_output_path,
               common.write_json is atomic.write_json, common.run_cache_dir is cache.run_cache_dir,
               callable(provenance), callable(common.provenance)],
    "submodules": [theory.angles.__name__, theory.arguments.__name__, common.atomic.__name__,
                   common.cache.__name__],
    "dirs": [sorted(set(theory.__all__) - set(dir(theory))),
             sorted(set(common.__all__) - set(dir(common)))],
}))
"""
    result = json.loads(_fresh(code, tmp_path))
    assert all(result["theory"]) and all(result["common"]), result
    assert result["theta_sh"] == pytest.approx(52.23875609296496)
    assert result["submodules"] == [
        "mcepm.theory.angles",
        "mcepm.theory.arguments",
        "mcepm.common.atomic",
        "mcepm.common.cache",
    ]
    assert result["dirs"] == [[], []]


@pytest.mark.parametrize("package", ["mcepm.theory", "mcepm.common"])
def test_the_lazy_packages_list_their_modules_and_export_no_module_name(package):
    """``_SUBMODULES`` is every module of the package's folder, an attribute on first use
    (``mcepm.common.provenance`` is bound eagerly instead); no lazily exported name is a module's
    name (importing the module would replace the name by the module)."""
    import importlib

    module = importlib.import_module(package)
    folder = ROOT / package.split(".")[1]
    modules = {info.name for info in pkgutil.iter_modules([str(folder)])}
    eager = {"provenance"} if package == "mcepm.common" else set()
    assert set(module._SUBMODULES) == modules - eager
    assert not set(module._EXPORTS) & modules


def test_the_api_exports_no_module_name():
    import mcepm

    modules = {info.name for info in pkgutil.iter_modules([str(ROOT / "api")])}
    assert set(mcepm._SUBMODULES) >= modules and not set(mcepm._EXPORTS) & set(mcepm._SUBMODULES)
