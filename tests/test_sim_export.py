"""Exports for ParaView (VTK/XDMF via meshio) and OVITO (extended XYZ), read back and checked."""

from __future__ import annotations

import meshio
import numpy as np
import pytest

from mcepm.cli import main
from mcepm.sim.parameters import MeshParameters, RunParameters
from mcepm.sim.run_file import read_run
from mcepm.sim.simulation import run_simulation


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    parameters = RunParameters(mesh=MeshParameters(n=10), seed=1).replace(
        loading__strain_max=5.0, output__snapshot_strains=(4.0,)
    )
    return run_simulation(parameters, tmp_path_factory.mktemp("export") / "run.h5")


@pytest.mark.parametrize("suffix", [".vtu", ".xdmf"])
def test_snapshot_round_trips_through_meshio(run_file, tmp_path, suffix):
    out = tmp_path / f"snapshot{suffix}"
    assert main(["export", str(run_file), "--snapshot", "0", "--out", str(out)]) == 0
    mesh = meshio.read(out)
    run = read_run(run_file)
    n_el = run.mesh["triangles"].shape[0]
    assert mesh.cells[0].data.shape == (n_el, 3)
    pressure = mesh.cell_data["p"][0]
    expected = -0.5 * (run.snapshots[0]["stress"][0] + run.snapshots[0]["stress"][1])
    np.testing.assert_allclose(pressure, expected)
    # Unfolded triangles keep their true (positive) areas, also across the periodic boundary.
    corners = mesh.points[mesh.cells[0].data][..., :2]
    edges = corners[:, 1:] - corners[:, :1]
    areas = 0.5 * (edges[:, 0, 0] * edges[:, 1, 1] - edges[:, 0, 1] * edges[:, 1, 0])
    np.testing.assert_allclose(areas, run.mesh["areas"], rtol=1e-10)


def test_active_sites_as_extended_xyz(run_file, tmp_path):
    out = tmp_path / "active.xyz"
    assert main(["export", str(run_file), "--out", str(out), "--strain-bin", "1.0"]) == 0
    lines = out.read_text().splitlines()
    run = read_run(run_file)
    frames, index, total = 0, 0, 0
    while index < len(lines):
        count = int(lines[index])
        header = lines[index + 1]
        assert (
            header.startswith('Lattice="1.0 0.0 0.0 0.0 1.0 0.0')
            and "Properties=species:S:1:pos:R:3" in header
        )
        assert "git_revision=" in header and "strain_low=" in header
        for site in lines[index + 2 : index + 2 + count]:
            x, y = map(float, site.split()[1:3])
            assert 0 <= x < 1 and 0 <= y < 1
        total += count
        frames += 1
        index += 2 + count
    assert frames == 5  # bins of width 1 over strains [0, 5]
    assert total == run.records["start_element"].size


@pytest.mark.parametrize(
    "arguments, fragment",
    [
        (["--out", "x.png"], "--out must end in"),
        (["--out", "x.vtu", "--snapshot", "7"], "--snapshot must be"),
        (["--out", "x.xyz", "--strain-bin", "0"], "--strain-bin must be > 0"),
        # 5e9 frames over strains [0, 5]: refused before any array is allocated
        (["--out", "x.xyz", "--strain-bin", "1e-9"], "at most 100000 are written"),
    ],
)
def test_export_rejects_bad_arguments(run_file, tmp_path, capsys, arguments, fragment):
    arguments = [a if not a.startswith("x.") else str(tmp_path / a) for a in arguments]
    assert main(["export", str(run_file), *arguments]) == 2
    assert fragment in capsys.readouterr().err


def test_export_of_a_run_without_snapshots_says_so(tmp_path, capsys):
    parameters = RunParameters(mesh=MeshParameters(n=8), seed=1).replace(
        loading__strain_max=1.0, output__snapshot_strains=()
    )
    plain = run_simulation(parameters, tmp_path / "plain.h5")
    out = tmp_path / "x.vtu"
    assert main(["export", str(plain), "--snapshot", "0", "--out", str(out)]) == 2
    assert "has no snapshots; use -1 (the final state)" in capsys.readouterr().err
    assert not out.exists()
    assert main(["export", str(plain), "--out", str(out)]) == 0  # the final state
