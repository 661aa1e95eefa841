"""Data reductions and sample definitions of the paper figures, on synthetic records (no simulation)."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mcepm.paper_figs import data, fig6_envelope, reduce
from mcepm.sim.parameters import RunParameters
from mcepm.sim.runner import parameters_hash


def test_measured_yield_is_the_mean_peak_over_two_mu():
    assert reduce.measured_yield([6.0, 7.0, 8.0], mu=2.0) == (7.0, 1.75)
    with pytest.raises(ValueError):
        reduce.measured_yield([])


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
        records={"start_strain": np.array([0.9, 1.0, 1.0, 1.05, 1.1, 2.0]),
                 "start_element": np.array([5, 2, 2, 4, 3, 1]),
                 "start_tension": np.array([0, 0, 1, 0, 0, 0], dtype=bool)},
        mesh={"areas": np.ones(6)})
    assert reduce.active_sites(run, 1.0, 0.1).tolist() == [2, 4, 5]  # 1.1 is outside [0.9, 1.1)
    assert reduce.active_sites(run, 2.0, 0.01).tolist() == [1]
    with pytest.raises(ValueError):
        reduce.active_sites(run, 1.0, 0.0)


def _synthetic_run(pressure, seed, phi_r_deg=40.0, c_r=0.5, noise=0.0):
    """Elastic rise (2 mu eps), a peak 10% above the residual, a linear drop, then a plateau at
    ``p sin(phi_r) + c_r cos(phi_r)`` (plus a small deterministic zig-zag)."""
    parameters = RunParameters().replace(loading__pressure=pressure, seed=seed, mesh__n=8)
    residual = pressure * math.sin(math.radians(phi_r_deg)) + c_r * math.cos(math.radians(phi_r_deg))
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
        expected = group["pressure"] * math.sin(math.radians(40.0)) + 0.5 * math.cos(math.radians(40.0))
        assert np.allclose(group["sigma_r"], expected) and np.allclose(group["p_r"], group["pressure"])
        assert group["sigma_y"] == pytest.approx(1.1 * expected)
        assert np.allclose(group["mark_values"], expected)  # the symbols sit on the plateau
    numbers = fig6_envelope.numbers(reduced)
    assert numbers["theta_mc_deg"] == pytest.approx(65.0)
    assert numbers["peak_fit_phi_deg"] == pytest.approx(
        math.degrees(math.asin(1.1 * math.sin(math.radians(40.0)))), abs=1e-3)


def test_sample_sets_follow_the_paper_counts_and_share_runs():
    paper = data.fig6_parameters("paper")
    assert sorted(paper) == [4.0, 8.0, 12.0, 16.0] and all(len(g) == 16 for g in paper.values())
    fig3 = data.fig3_parameters("paper")
    assert len(fig3) == 3 and all(p.mesh.n == 80 and p.loading.pressure == 8.0 for p in fig3)
    # Fig. 3 samples are the first seeds of the p = 8 set of Fig. 6: simulated once
    assert [parameters_hash(p) for p in fig3] == [parameters_hash(p) for p in paper[8.0][:3]]
    assert len(data.required_runs("paper")) == 64 + 1  # + the quick-size Fig. 2 selection run
    quick = data.required_runs("quick")
    assert len(quick) == 12 and all(p.mesh.n == 32 for p in quick)  # Fig. 2 selection = Fig. 3 seed 0
    probe = data.fig2_probe_parameters("quick", (5,))
    assert probe.output.probe_elements == (5,)
    assert probe.replace(output__probe_elements=()) == data.fig2_selection_parameters("quick")
    with pytest.raises(ValueError, match="preset"):
        data.sample_set("huge")


def test_cache_folder_precedence(tmp_path, monkeypatch):
    monkeypatch.delenv("MCEPM_CACHE", raising=False)
    assert data.cache_dir() == data.DEFAULT_CACHE.expanduser()
    monkeypatch.setenv("MCEPM_CACHE", str(tmp_path / "env"))
    assert data.cache_dir() == tmp_path / "env"
    assert data.cache_dir(tmp_path / "arg") == tmp_path / "arg"
