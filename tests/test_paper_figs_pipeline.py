"""The figure pipeline end to end on the test-size ``tiny`` sample set (n = 10, 1 sample, short runs).

Checks that ``make`` produces every PDF/PNG, non-empty and carrying provenance, a complete
``summary.json``, and that re-plotting reuses the cache (no new simulation).
"""
from __future__ import annotations

import json

import pytest
from PIL import Image

from mcepm.paper_figs import data, fig2_mohr_coulomb, make

FIGURE_NAMES = ("fig1_far_fields", "fig2_mohr_coulomb", "fig3_stress_strain", "fig6_envelope")
KEY_NUMBERS = ("sigma_y_over_c", "eps_y", "peak_strain_over_eps_y_mean", "residual_stress_over_c_p8_mean",
               "phi_r_deg", "c_r_over_c", "theta_mc_deg", "theta_max_theory_deg", "theta_sh_theory_deg",
               "sigma_r_over_c_by_p", "sigma_y_over_c_by_p")


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    root = tmp_path_factory.mktemp("figures")
    out, cache = root / "out", root / "cache"
    figures = make.main(["--preset", "tiny", "--out", str(out), "--cache", str(cache), "--workers", "1"])
    return out, cache, figures


def test_every_figure_is_written_with_provenance(pipeline):
    out, _, figures = pipeline
    assert sorted(figures) == ["fig1", "fig2", "fig3", "fig6"]
    for name in FIGURE_NAMES:
        pdf, png = out / f"{name}.pdf", out / f"{name}.png"
        assert pdf.stat().st_size > 5_000 and png.stat().st_size > 5_000
        head = pdf.read_bytes()
        assert head.startswith(b"%PDF") and b"git_revision=" in head and b"mcepm" in head
        info = Image.open(png).info
        assert info["mcepm_version"] and info["git_revision"] and info["created_utc"]
        json.loads(info["parameters"])
    assert not list(out.glob(".*"))  # no temporary files left behind


def test_summary_holds_the_key_numbers(pipeline):
    out, _, _ = pipeline
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"provenance", "preset", "paper", "key_numbers", "figures"}
    assert summary["preset"] == "tiny" and summary["provenance"]["git_revision"]
    assert set(KEY_NUMBERS) <= set(summary["key_numbers"])
    assert summary["paper"]["phi_r_deg"] == 40.0
    numbers = summary["figures"]["fig6"]["numbers"]
    assert set(numbers["pressures"]) == {"4", "8"}
    assert 0.0 < numbers["phi_r_deg"] < 90.0
    fig3 = summary["figures"]["fig3"]["numbers"]
    assert fig3["n_samples"] == 1 and set(fig3["active_sites"]) == {"1.25", "1.6", "2.5", "3.7"}
    assert summary["key_numbers"]["eps_y"] == pytest.approx(summary["key_numbers"]["sigma_y_over_c"] / 2.0,
                                                             abs=1e-3)
    for entry in summary["figures"].values():
        assert all(str(out) in f for f in entry["files"])


def test_replotting_reuses_the_cache_and_keeps_other_entries(pipeline):
    out, cache, _ = pipeline
    runs_before = sorted(p.name for p in cache.iterdir())
    assert len(runs_before) == len(data.required_runs("tiny")) + 1  # + the Fig. 2 probe run
    before = (out / "fig3_stress_strain.png").stat().st_mtime_ns
    make.main(["--preset", "tiny", "--out", str(out), "--cache", str(cache), "--only", "fig3"])
    assert sorted(p.name for p in cache.iterdir()) == runs_before
    assert (out / "fig3_stress_strain.png").stat().st_mtime_ns >= before
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(summary["figures"]) == ["fig1", "fig2", "fig3", "fig6"]


def test_a_script_runs_alone_from_the_cache(pipeline, tmp_path):
    _, cache, _ = pipeline
    runs_before = sorted(p.name for p in cache.iterdir())
    written = fig2_mohr_coulomb.main(["--preset", "tiny", "--out", str(tmp_path), "--cache", str(cache)])
    assert sorted(p.name for p in written) == ["fig2_mohr_coulomb.pdf", "fig2_mohr_coulomb.png"]
    assert sorted(p.name for p in cache.iterdir()) == runs_before
