"""Data reductions and sample definitions of the paper figures, on synthetic records (no
simulation)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mcepm.common.cache import DEFAULT_CACHE
from mcepm.paper_figs import data, fig6_envelope, reduce
from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.parameters import RunParameters
from mcepm.sim.simulation import parameters_hash


def test_measured_yield_is_the_mean_peak_over_two_mu():
    assert reduce.measured_yield([6.0, 7.0, 8.0], ElasticModuli(mu=2.0)) == (7.0, 1.75)
    with pytest.raises(ValueError):
        reduce.measured_yield([], ElasticModuli())


def test_most_active_element_skips_tension_and_breaks_ties_by_lowest_id():
    # element 0: 4 starts (one in tension); 1 and 3: 3 starts each; 2: none
    element = np.array([0, 0, 0, 0, 1, 1, 1, 3, 3, 3])
    tension = np.array([0, 1, 0, 0, 0, 0, 0, 0, 0, 0], dtype=bool)
    counts, in_tension = reduce.event_counts(element, tension, 4)
    assert counts.tolist() == [4, 3, 0, 3] and in_tension.tolist() == [1, 0, 0, 0]
    assert reduce.most_active_element(element, tension, 4) == 1
    # when every active element yielded in tension, the most active one overall is taken
    assert reduce.most_active_element(element, np.ones(10, dtype=bool), 4) == 0


def test_yield_rows_pick_the_last_row_of_the_start_substep():
    substep = np.array([0, 1, 1, 2, 3, 3, 3, 5])
    start_substep = np.array([1, 3, 3, 5])
    start_element = np.array([7, 7, 8, 7])
    assert reduce.yield_rows(substep, start_substep, start_element, 7).tolist() == [2, 6, 7]
    assert reduce.yield_rows(substep, start_substep, start_element, 8).tolist() == [6]
    assert reduce.yield_rows(substep, start_substep, start_element, 9).size == 0
    with pytest.raises(ValueError):
        reduce.yield_rows(substep, np.array([4]), np.array([7]), 7)


def test_active_sites_are_the_unique_starts_in_a_half_open_window():
    run = SimpleNamespace(
        records={
            "start_strain": np.array([0.9, 1.0, 1.0, 1.05, 1.1, 2.0]),
            "start_element": np.array([5, 2, 2, 4, 3, 1]),
            "start_tension": np.array([0, 0, 1, 0, 0, 0], dtype=bool),
        },
        mesh={"areas": np.ones(6)},
    )
    assert reduce.active_sites(run, 1.0, 0.1).tolist() == [2, 4, 5]  # 1.1 is outside [0.9, 1.1)
    assert reduce.active_sites(run, 2.0, 0.01).tolist() == [1]
    with pytest.raises(ValueError):
        reduce.active_sites(run, 1.0, 0.0)


def _synthetic_run(pressure, seed, phi_r_deg=40.0, c_r=0.5, noise=0.0):
    """Elastic rise (2 mu eps), a peak 10% above the residual, a linear drop, then a plateau at
    ``p sin(phi_r) + c_r cos(phi_r)`` (plus a small deterministic zig-zag)."""
    parameters = RunParameters().replace(loading__pressure=pressure, seed=seed, mesh__n=8)
    residual = pressure * math.sin(math.radians(phi_r_deg)) + c_r * math.cos(
        math.radians(phi_r_deg)
    )
    peak = 1.1 * residual
    eps_peak = peak / 2.0
    strain = np.array([0.0, eps_peak, eps_peak, 2 * eps_peak, 4 * eps_peak])
    sigma = np.array([0.0, peak, peak, residual, residual])
    strain = np.concatenate([strain, np.linspace(4 * eps_peak, 8 * eps_peak, 101)[1:]])
    zigzag = noise * (-1.0) ** np.arange(100)
    sigma = np.concatenate([sigma, residual + zigzag])
    records = {"strain": strain, "sigma": sigma, "p": np.full(strain.size, float(pressure))}
    return SimpleNamespace(parameters=parameters, records=records)


def test_fig6_reduction_recovers_a_known_envelope():
    groups = {p: [_synthetic_run(p, seed) for seed in range(2)] for p in (4.0, 8.0, 12.0, 16.0)}
    reduced = fig6_envelope.reduce_runs(groups)
    assert reduced["fit"].phi_r_deg == pytest.approx(40.0, abs=1e-9)
    assert reduced["fit"].c_r == pytest.approx(0.5, abs=1e-9)
    for group in reduced["groups"]:
        expected = group["pressure"] * math.sin(math.radians(40.0)) + 0.5 * math.cos(
            math.radians(40.0)
        )
        assert np.allclose(group["sigma_r"], expected) and np.allclose(
            group["p_r"], group["pressure"]
        )
        assert group["sigma_y"] == pytest.approx(1.1 * expected)
        assert np.allclose(group["mark_values"], expected)  # the symbols sit on the plateau
    numbers = fig6_envelope.numbers(reduced)
    assert numbers["theta_mc_deg"] == pytest.approx(65.0)
    assert numbers["peak_fit_phi_deg"] == pytest.approx(
        math.degrees(math.asin(1.1 * math.sin(math.radians(40.0)))), abs=1e-3
    )


def test_sample_sets_follow_the_paper_counts_and_share_runs():
    paper = data.fig6_parameters("paper")
    assert sorted(paper) == [4.0, 8.0, 12.0, 16.0] and all(len(g) == 16 for g in paper.values())
    fig3 = data.fig3_parameters("paper")
    assert len(fig3) == 3 and all(p.mesh.n == 80 and p.loading.pressure == 8.0 for p in fig3)
    # Fig. 3 samples are the first seeds of the p = 8 set of Fig. 6: simulated once
    assert [parameters_hash(p) for p in fig3] == [parameters_hash(p) for p in paper[8.0][:3]]
    old_figures = ("fig2", "fig3", "fig6")
    assert len(data.required_runs("paper", old_figures)) == 64 + 1  # + the quick-size Fig. 2 run
    quick = data.required_runs("quick", old_figures)
    assert len(quick) == 12 and all(
        p.mesh.n == 32 for p in quick
    )  # Fig. 2 selection = Fig. 3 seed 0
    probe = data.fig2_probe_parameters("quick", (5,))
    assert probe.output.probe_elements == (5,)
    assert probe.replace(output__probe_elements=()) == data.fig2_selection_parameters("quick")
    with pytest.raises(ValueError, match="preset"):
        data.sample_set("huge")


def test_cache_folder_precedence(tmp_path, monkeypatch):
    monkeypatch.delenv("MCEPM_CACHE", raising=False)
    assert data.cache_dir() == DEFAULT_CACHE.expanduser()
    monkeypatch.setenv("MCEPM_CACHE", str(tmp_path / "env"))
    assert data.cache_dir() == tmp_path / "env"
    assert data.cache_dir(tmp_path / "arg") == tmp_path / "arg"


def test_correlation_figure_runs_share_the_figure_and_suite_runs():
    from mcepm.validation.suite import PRESETS, plan_runs

    quick = data.sample_set("quick")
    fig5 = data.fig5_parameters("quick")
    assert [p.loading.beta_deg for p in fig5] == [0.0, 0.0, 15.0, 15.0, 30.0, 30.0]
    assert [p.seed for p in fig5] == list(range(6))  # beta-major, as the suite numbers its seeds
    assert all(
        p.loading.strain_max == data.fig3_parameters("quick")[0].loading.strain_max for p in fig5
    )
    fig3_hashes = [parameters_hash(p) for p in data.fig3_parameters("quick")]
    assert [parameters_hash(p) for p in fig5[:2]] == fig3_hashes[:2]  # beta = 0 runs are Fig. 3's
    assert [parameters_hash(p) for p in data.fig4_parameters("quick")] == fig3_hashes
    assert len(data.fig4_parameters("paper")) == 16  # the paper's sample count
    # Figs. 7 and 8 use exactly the validation suite's quick runs (the same cache files)
    suite = plan_runs(PRESETS["quick"], list(data.ANGLE_FAMILIES))
    assert [parameters_hash(s.parameters) for s in data.suite_specs("quick")] == [
        parameters_hash(s.parameters) for s in suite
    ]
    assert len(suite) == 50 and quick.fig5_samples == 2  # 4 x 8 pre-peak + 3 x 6 post-peak
    assert len(data.required_runs("quick")) == 12 + 4 + 50  # 4 new Fig. 5 runs at beta = 15, 30
    assert {s.group for s in data.suite_specs("quick", ("prepeak:phi65",))} == {"prepeak:phi65"}
    assert data.suite_preset("paper") is PRESETS["paper"]
    assert data.suite_preset("tiny").n == 10
    # the uncropped-map settings differ from the suite's only in what is kept, not in the S windows
    assert data.FULL_MAPS.s_centres_frac == data.ANALYSIS.s_centres_frac
    assert data.FULL_MAPS.s_width_frac == data.ANALYSIS.s_width_frac


def test_by_beta_groups_and_sorts():
    items = [SimpleNamespace(beta_deg=b, k=k) for k, b in enumerate([30.0, 0.0, 30.0, 15.0])]
    groups = reduce.by_beta(items)
    assert list(groups) == [0.0, 15.0, 30.0] and [i.k for i in groups[30.0]] == [0, 2]


#: sin(phi) of the lobes' friction angle, phi = 65 deg
SIN_PHI65 = math.sin(math.radians(65.0))


def _lobe_map(n, box, beta_deg, s=SIN_PHI65, positive=True, noise=0.0, seed=0):
    """Box-frame map of the (positive part of the) Eshelby lobe -(cos 4t + s cos 2t)/r^2 with t
    measured from the loading axis at beta; zero at the origin."""
    from mcepm.validation.observables.correlation import lag_axes

    x, y = lag_axes((n, n), box)
    gx, gy = np.meshgrid(x, y)
    t = np.arctan2(gy, gx) - math.radians(beta_deg)
    f = -np.cos(4 * t) - s * np.cos(2 * t)
    if positive:
        f = np.maximum(f, 0.0)
    r2 = gx**2 + gy**2
    values = np.where(r2 > 0, f / np.where(r2 > 0, r2, 1.0), 0.0)
    values = values + noise * np.random.default_rng(seed).standard_normal(values.shape) / r2.mean()
    return values, x, y


def test_loading_frame_map_rotates_box_maps_into_the_loading_frame():
    box = (1.0, 1.0)
    straight, x, y = _lobe_map(128, box, 0.0)
    for beta in (0.0, 15.0, 30.0):
        rotated, _, _ = _lobe_map(128, box, beta)
        u, image = reduce.loading_frame_map(rotated, x, y, beta, 0.2, 41)
        _, reference = reduce.loading_frame_map(straight, x, y, 0.0, 0.2, 41)
        gu, gv = np.meshgrid(u, u)
        ring = (np.hypot(gu, gv) > 0.08) & (np.hypot(gu, gv) < 0.18)
        scale = np.abs(reference[ring]).max()
        assert np.max(np.abs(image[ring] - reference[ring])) < 0.12 * scale  # bilinear error only
    # the loading-frame x axis is the extension axis: a point mass at (r cos b, r sin b) in the box
    spike = np.zeros((128, 128))
    spike[64 + 13, 64 + 22] = 1.0  # box lag (22, 13) cells: 30.6 deg from x
    u, image = reduce.loading_frame_map(spike, x, y, math.degrees(math.atan2(13, 22)), 0.3, 121)
    iv, iu = np.unravel_index(np.nanargmax(image), image.shape)
    assert u[iv] == pytest.approx(0.0, abs=0.006)
    assert u[iu] == pytest.approx(math.hypot(13, 22) / 128, abs=0.006)
    _, outside = reduce.loading_frame_map(spike, x, y, 45.0, 0.5, 11)
    assert np.isnan(outside[0, 0]) and np.isfinite(outside[5, 5])


def test_symmetric_limit_ignores_the_zero_lag_spike():
    values, x, y = _lobe_map(64, (1.0, 1.0), 0.0)
    values[32, 32] = 1e9
    limit = reduce.symmetric_limit(values, x, y, 0.1, 100.0)
    gx, gy = np.meshgrid(x, y)
    assert limit == pytest.approx(np.abs(values[np.hypot(gx, gy) >= 0.1]).max())
    with pytest.raises(ValueError):
        reduce.symmetric_limit(values, x, y, 10.0)


def _wrapped_gaussians(theta_deg, background, peaks):
    """The test's own profile: Gaussians summed over the images ``theta + 180 n``, n = -2..2."""
    theta = np.asarray(theta_deg, dtype=float)
    out = np.full(theta.shape, background)
    for amplitude, centre, width in peaks:
        for n in range(-2, 3):
            out = out + amplitude * np.exp(-0.5 * ((theta - centre - 180.0 * n) / width) ** 2)
    return out


def test_fit_objects_draw_their_own_curves():
    """Figures draw ``fit.curve(theta)`` (no re-typed model): each curve is the fitted model."""
    from mcepm.validation.observables.angular import harmonic_fit
    from mcepm.validation.observables.envelope import fit_envelope
    from mcepm.validation.observables.peak_fit import fit_single_peak, fit_two_peaks

    theta = np.arange(72) * 2.5
    truth = _wrapped_gaussians(theta, 0.3, [(1.0, 60.0, 9.0), (1.0, 120.0, 9.0)])
    fit = fit_two_peaks(theta, truth)
    assert fit.theta_sh_deg == pytest.approx(60.0, abs=1e-4)
    assert np.allclose(fit.curve(theta), truth, atol=1e-6)
    assert fit.curve(theta.reshape(8, 9)).shape == (8, 9)
    single = fit_single_peak(
        theta, _wrapped_gaussians(theta, 0.0, [(2.0, 170.0, 12.0)]), window_deg=(90.0, 270.0)
    )
    # a peak near 180 wraps onto 0: the image sum carries it over
    assert single.curve([5.0])[0] == pytest.approx(
        2.0 * math.exp(-0.5 * (15.0 / 12.0) ** 2), rel=1e-4
    )
    t = np.radians(theta)
    values = 0.1 - np.cos(4 * t) - 0.9 * np.cos(2 * t) + 0.05 * np.sin(2 * t) + 0.02 * np.sin(4 * t)
    harmonic = harmonic_fit(t, values, 2)
    assert np.allclose(harmonic.curve(theta), values, atol=1e-10)
    pressures = np.array([4.0, 8.0, 12.0, 16.0])
    envelope = fit_envelope(pressures, 0.5 * pressures + 0.8)
    assert np.allclose(envelope.curve([0.0, 20.0]), [0.8, 10.8], atol=1e-12)
    assert envelope.phi_r_deg == pytest.approx(30.0)


def _synthetic_analyses(betas, n=64, noise=0.0):
    """Runs with lag-0 C maps of a rotated Eshelby lobe (raw = connected + 1), n_pairs ample."""
    from mcepm.validation.observables.correlation import CorrelationMap

    key = ((0.25, 1.0), 0)
    out = []
    for k, beta in enumerate(betas):
        values, x, y = _lobe_map(n, (1.0, 1.0), beta, noise=noise, seed=k)
        connected = CorrelationMap(values=values, x=x, y=y, n_samples=10)
        raw = CorrelationMap(values=values + 1.0, x=x, y=y, n_samples=10)
        out.append(
            SimpleNamespace(
                beta_deg=beta,
                c_maps={key: {"raw": raw, "connected": connected}},
                c_counts={key[0]: (10, 10, 1000, 10_000)},
                geometry=SimpleNamespace(h=1.0 / 32, box=(1.0, 1.0)),
            )
        )
    return key, out


def test_c_profile_and_harmonic_fit_match_the_theta_max_estimators():
    from mcepm.validation.observables import AnalysisSettings, theta_max_measurement
    from mcepm.validation.observables.peak_fit import fit_single_peak

    settings = AnalysisSettings()
    key, analyses = _synthetic_analyses([0.0, 0.0, 15.0, 30.0, 30.0], noise=0.02)
    rng = np.random.default_rng(0)
    h, l_min = 1.0 / 32, 1.0
    far = (settings.far_r_min_h * h, settings.far_r_max_l * l_min)
    harmonic = reduce.pooled_harmonic_fit(
        analyses, key, "connected", *far, radial_power=settings.far_radial_power, kmax=settings.kmax
    )
    expected = theta_max_measurement(
        analyses, rng, settings=settings, estimator="far_field", n_boot=0
    )
    assert harmonic.theta_sym_deg == pytest.approx(expected.estimate, abs=1e-9)
    theta, profile, per_beta = reduce.c_profile(
        analyses, key, "connected", *far, radial_power=settings.far_radial_power
    )
    assert sorted(per_beta) == [0.0, 15.0, 30.0] and theta.size == settings.c_bins
    gauss = theta_max_measurement(
        analyses, rng, settings=settings, estimator="far_field_gauss", n_boot=0
    )
    assert fit_single_peak(theta, profile, window_deg=(0.0, 90.0)).peak.center_deg == pytest.approx(
        gauss.estimate, abs=1e-9
    )
    paper = (settings.paper_r_min_h * h, settings.paper_r_max_l * l_min)
    theta, profile, _ = reduce.c_profile(analyses, key, "raw", *paper, radial_power=0.0)
    estimate = theta_max_measurement(analyses, rng, settings=settings, estimator="paper", n_boot=0)
    try:
        ours = fit_single_peak(theta, profile, window_deg=(0.0, 90.0)).peak.center_deg
    except ValueError:
        ours = None
    assert (ours is None and estimate.estimate is None) or ours == pytest.approx(
        estimate.estimate, abs=1e-9
    )
    with pytest.raises(ValueError):
        reduce.c_profile(analyses, ((0.0, 0.5), 0), "raw", *paper)


def test_zero_lag_averages_runs_per_beta_then_betas():
    from mcepm.validation.observables.correlation import CorrelationMap

    x = y = np.arange(-2, 2) * 0.25

    def run(beta, s0, weight):
        values = np.zeros((4, 4))
        values[2, 2] = s0
        return SimpleNamespace(beta_deg=beta, s_maps={1.4: CorrelationMap(values, x, y, weight)})

    analyses = [run(0.0, 1.0, 1), run(0.0, 4.0, 3), run(15.0, 10.0, 2)]
    assert reduce.zero_lag(analyses, 1.4) == pytest.approx(0.5 * ((1.0 + 12.0) / 4 + 10.0))
    with pytest.raises(ValueError):
        reduce.zero_lag(analyses, 2.5)


def test_fig8_cosine_error_bars_enclose_the_mapped_interval():
    import math

    from mcepm.paper_figs.fig8_angles_vs_friction import _cos2, _cosine_error

    value = _cos2(60.0)
    (below,), (above,) = _cosine_error(value, (58.0, 63.0))
    assert value - below == pytest.approx(math.cos(math.radians(126.0)))  # the larger angle
    assert value + above == pytest.approx(math.cos(math.radians(116.0)))
    assert _cosine_error(value, (None, None)) is None


def test_analyses_are_shared_through_an_explicit_memo_not_module_state(tmp_path):
    """Figures share analyses through the AnalysisMemo of one make invocation: what a memo holds
    is returned without touching any run; the module keeps no cache of its own (a new memo
    starts empty)."""
    from mcepm.paper_figs import data
    from mcepm.sim.simulation import parameters_hash

    parameters = data.fig3_parameters("tiny")[:1]
    memo = data.AnalysisMemo()
    key = (str(tmp_path.resolve()), parameters_hash(parameters[0]), data.ANALYSIS)
    sentinel = object()
    memo.analyses[key] = sentinel
    assert data.analyse(parameters, tmp_path, memo=memo) == [sentinel]
    assert not data.AnalysisMemo().analyses and not data.AnalysisMemo().rows
    module_dicts = [
        name
        for name, value in vars(data).items()
        if isinstance(value, dict) and not name.isupper() and not name.startswith("__")
    ]
    assert module_dicts == []


def test_fig8_selects_rows_by_their_estimator_not_their_name():
    """Fig. 8 sorts a family's rows by ``Row.estimator``: the primary row is a point, the
    permanent-band row a band entry, every other estimator an 'other' value, whatever the names."""
    from mcepm.paper_figs import fig8_angles_vs_friction
    from mcepm.validation.suite.plan import Case
    from mcepm.validation.suite.report import Row

    case = Case("phi65", 65.0)
    rows = [
        Row("a", 58.5, 61.0, 60.0, 62.0, tolerance=3.0, passed=True),
        Row("b", 58.5, 59.0, 58.0, 60.0, estimator="plastic_field"),
        Row("c", None, 0.8, 0.7, 0.9, estimator="permanent_band", details={"band_formed": True}),
        Row("d", 0.0, 6.5, 5.0, 8.0, estimator="band_flow_rotation"),
    ]
    reduced = fig8_angles_vs_friction.reduce_rows({"phi65": {"case": case, "theta_sh": rows}})
    assert [p["row"] for p in reduced["points"]] == ["a"]
    assert set(reduced["others"]) == {"b", "d"}
    assert reduced["bands"] == {"c": {"persistence": 0.8, "ci90": [0.7, 0.9], "band_formed": True}}
