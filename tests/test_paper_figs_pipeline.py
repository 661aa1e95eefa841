"""The figure pipeline end to end on the test-size ``tiny`` sample set (n = 10, 1 sample, short
runs).

Checks that ``make`` produces every PDF/PNG, non-empty and carrying provenance, a complete
``summary.json``, and that re-plotting reuses the cache (no new simulation).
"""

from __future__ import annotations

import json

import pytest
from PIL import Image

from mcepm.paper_figs import data, fig2_mohr_coulomb, fig8_angles_vs_friction, make
from mcepm.sim.simulation import parameters_hash

FIGURE_NAMES = (
    "fig1_far_fields",
    "fig2_mohr_coulomb",
    "fig3_stress_strain",
    "fig4_structure_maps",
    "fig5_theta_sh",
    "fig6_envelope",
    "fig7_two_time",
    "fig8_angles_vs_friction",
    "fig9_biaxial",
)
FIGURE_KEYS = ["fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9"]
KEY_NUMBERS = (
    "sigma_y_over_c",
    "eps_y",
    "peak_strain_over_eps_y_mean",
    "residual_stress_over_c_p8_mean",
    "phi_r_deg",
    "c_r_over_c",
    "theta_mc_deg",
    "theta_max_theory_deg",
    "theta_sh_theory_deg",
    "sigma_r_over_c_by_p",
    "sigma_y_over_c_by_p",
    "theta_sh_beta0_by_strain_deg",
    "theta_sh_late_deg",
    "theta_sh_late_ci90_deg",
    "theta_sh_by_strain_deg",
    "theta_max_far_field_deg",
    "theta_max_far_field_ci90_deg",
    "theta_max_far_field_gauss_deg",
    "theta_max_paper_estimator_deg",
    "theta_max_first_generation_deg",
    "angles_vs_phi_deg",
)


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    root = tmp_path_factory.mktemp("figures")
    out, cache = root / "out", root / "cache"
    figures = make.main(
        ["--preset", "tiny", "--out", str(out), "--cache", str(cache), "--workers", "1"]
    )
    return out, cache, figures


def test_every_figure_is_written_with_provenance(pipeline):
    out, _, figures = pipeline
    assert sorted(figures) == FIGURE_KEYS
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
    assert summary["key_numbers"]["eps_y"] == pytest.approx(
        summary["key_numbers"]["sigma_y_over_c"] / 2.0, abs=1e-3
    )
    for entry in summary["figures"].values():
        assert all(str(out) in f for f in entry["files"])
    fig4 = summary["figures"]["fig4"]["numbers"]
    assert set(fig4["maps"]) == {"1.4", "2.5", "3.7"} and fig4["betas_deg"] == [0.0]
    fig5 = summary["figures"]["fig5"]["numbers"]
    assert fig5["betas_deg"] == list(data.sample_set("tiny").fig5_betas)
    assert set(fig5["profile_fits"]) == {"1.4", "1.6", "2.5", "3.7"}
    fig7 = summary["figures"]["fig7"]["numbers"]
    assert "theta_max_phi65" in fig7["estimators"] and fig7["window_over_eps_y"] == [0.25, 1.0]
    fig8 = summary["figures"]["fig8"]["numbers"]
    assert set(fig8["points"]) == {
        "theta_max_phi65",
        "theta_max_phi30",
        "theta_max_phi0",
        "theta_max_phi65_dilatancy0.2",
        "theta_sh_phi65",
        "theta_sh_phi65_dilatancy0.2",
        "theta_sh_phi30",
    }
    assert fig8["points"]["theta_sh_phi65"]["theory_deg"] == pytest.approx(58.473, abs=1e-3)
    assert fig8["points"]["theta_max_phi65_dilatancy0.2"]["theory_deg"] == pytest.approx(
        53.028, abs=1e-3
    )


def test_replotting_reuses_the_cache_and_keeps_other_entries(pipeline):
    out, cache, _ = pipeline
    runs_before = sorted(p.name for p in cache.glob("run-*.h5"))
    # + the Fig. 2 probe run
    assert (
        len(runs_before) == len(data.required_runs("tiny", data.SIMULATED_FIGURES + ("fig9",))) + 1
    )
    before = (out / "fig3_stress_strain.png").stat().st_mtime_ns
    make.main(["--preset", "tiny", "--out", str(out), "--cache", str(cache), "--only", "fig3"])
    assert sorted(p.name for p in cache.glob("run-*.h5")) == runs_before
    assert (out / "fig3_stress_strain.png").stat().st_mtime_ns >= before
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(summary["figures"]) == FIGURE_KEYS


def test_the_angle_figures_use_the_validation_suites_runs(pipeline):
    _, cache, _ = pipeline
    files = {p.name for p in cache.glob("run-*.h5")}
    suite_runs = data.suite_specs("tiny")
    assert len(suite_runs) == 7  # 4 pre-peak cases + 3 post-peak cases, one beta, one sample
    assert all(f"run-{parameters_hash(spec.parameters)}.h5" in files for spec in suite_runs)


def test_a_script_runs_alone_from_the_cache(pipeline, tmp_path):
    _, cache, _ = pipeline
    runs_before = sorted(p.name for p in cache.glob("run-*.h5"))
    written = fig2_mohr_coulomb.main(
        ["--preset", "tiny", "--out", str(tmp_path), "--cache", str(cache)]
    )
    assert sorted(p.name for p in written) == ["fig2_mohr_coulomb.pdf", "fig2_mohr_coulomb.png"]
    written = fig8_angles_vs_friction.main(
        ["--preset", "tiny", "--out", str(tmp_path), "--cache", str(cache)]
    )
    assert sorted(p.name for p in written) == [
        "fig8_angles_vs_friction.pdf",
        "fig8_angles_vs_friction.png",
    ]
    assert all(p.stat().st_size > 5_000 for p in written)
    assert sorted(p.name for p in cache.glob("run-*.h5")) == runs_before


def test_fig9_is_made_by_default_and_draws_the_biaxial_test(pipeline):
    out, cache, figures = pipeline
    assert "fig9" in figures and (out / "fig9_biaxial.png").is_file()
    runs_before = sorted(p.name for p in cache.glob("run-*.h5"))
    result = make.main(
        [
            "--preset",
            "tiny",
            "--out",
            str(out),
            "--cache",
            str(cache),
            "--workers",
            "1",
            "--only",
            "fig9",
        ]
    )
    assert sorted(p.name for p in cache.glob("run-*.h5")) == runs_before  # the default's runs
    numbers = result["fig9"]["numbers"]
    assert numbers == figures["fig9"]["numbers"]
    assert (out / "fig9_biaxial.png").is_file() and (out / "fig9_biaxial.pdf").is_file()
    assert numbers["theta_sh_theory_deg"] == pytest.approx(58.47, abs=0.01)
    assert numbers["roscoe_deg"] == 45.0
    samples = data.suite_preset("tiny").biaxial_samples
    assert len(numbers["band_angles_deg"]) == samples
    # panels (g, h): the pre-peak maps at phi = 65 and 30 with eq:thetaMax; at tiny too few pairs
    # for the estimator (the suite's min_pairs), which is then named
    prepeak = numbers["prepeak"]
    assert [entry["phi_deg"] for entry in prepeak] == [65.0, 30.0]
    assert [entry["theta_max_theory_deg"] for entry in prepeak] == pytest.approx(
        [51.548, 48.590], abs=1e-3
    )
    for entry in prepeak:
        assert entry["runs"] == samples and entry["event_pairs"] >= 0
        assert (entry["theta_max_measured_deg"] is None) == (entry["theta_max_error"] is not None)
        if entry["event_pairs"] < 100:
            assert entry["theta_max_error"] == f"{entry['event_pairs']} pairs < min_pairs = 100"
    summary = json.loads((out / "summary.json").read_text())
    assert "fig9" in summary["figures"] and "fig3" in summary["figures"]  # other entries kept


def test_fig8_panel_c_reads_the_shipped_study_tables():
    from studies.shared.size_readings import biaxial_size_report, study_report

    finite = fig8_angles_vs_friction.finite_size_points()
    assert finite is not None  # the tables ship as package data
    periodic, biaxial = finite["periodic"], finite["biaxial"]
    assert [s["n"] for s in periodic["sizes"]] == sorted(s["n"] for s in periodic["sizes"])
    assert len(periodic["sizes"]) >= 3 and len(biaxial["sizes"]) >= 2
    # the panel draws the studies' own result tables: the studies' readings of the shipped suite
    # tables give them again (the figure reads data, the study's code is not imported by it)
    paths = [s["path"] for s in periodic["sizes"]]
    again = study_report(paths, periodic["theory"])
    assert again["inverse_n"] == periodic["inverse_n"] and again["verdict"] == periodic["verdict"]
    again = biaxial_size_report([s["path"] for s in biaxial["sizes"]], biaxial["theory"])
    assert again["verdict"] == biaxial["verdict"]
    assert again["difference"] == pytest.approx(biaxial["difference"], rel=1e-12)
    assert [s["n"] for s in finite["biaxial_also"]] == [80]
    reduced = {
        "points": [],
        "others": {},
        "bands": {},
        "suite_preset": "tiny",
        "mesh_n": 10,
        "finite_size": finite,
    }
    summary = fig8_angles_vs_friction.numbers(reduced)["finite_size_theta_sh"]
    assert set(summary["biaxial"]["sizes"]) == {s["n"] for s in biaxial["sizes"]}
    assert summary["periodic"]["basis"] == periodic["basis"]
    # an extrapolation the study's rule 1 rejects is neither a number nor a point of the panel
    assert (summary["periodic"]["theta_inf_deg"] is None) == (not periodic["adequate"])
    import matplotlib.pyplot as plt

    plt.close(fig8_angles_vs_friction.draw(reduced))


@pytest.mark.parametrize("adequate", [True, False])
def test_fig8_panel_c_draws_theta_inf_only_when_the_1_over_n_fit_is_adequate(adequate):
    import matplotlib.pyplot as plt

    finite = fig8_angles_vs_friction.finite_size_points()
    finite = {**finite, "periodic": {**finite["periodic"], "adequate": adequate}}
    figure, axis = plt.subplots()
    try:
        fig8_angles_vs_friction._draw_finite_size(axis, finite)
        labels = axis.get_legend_handles_labels()[1]
    finally:
        plt.close(figure)
    assert any("CI" in label and "theta_\\infty" in label for label in labels) == adequate
    assert any("rejected" in label for label in labels) == (not adequate)
