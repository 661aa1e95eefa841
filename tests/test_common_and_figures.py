"""Atomic output, provenance records, and the Fig. 1 script (runs end to end on a tmp folder)."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest
from PIL import Image

from mcepm.common import atomic_output_path, provenance, write_json
from mcepm.paper_figs import fig1_far_fields
from mcepm.theory import theta_max


def test_atomic_output_leaves_nothing_when_the_writer_fails(tmp_path):
    target = tmp_path / "result.txt"
    with pytest.raises(RuntimeError):
        with atomic_output_path(target) as temporary:
            temporary.write_text("half")
            raise RuntimeError("killed mid-write")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_atomic_output_replaces_existing_file_only_on_success(tmp_path):
    target = tmp_path / "result.txt"
    target.write_text("old")
    with atomic_output_path(target) as temporary:
        assert temporary.suffix == ".txt" and temporary != target
        temporary.write_text("new")
        assert target.read_text() == "old"
    assert target.read_text() == "new"


def test_write_json_round_trips_into_a_new_folder_and_leaves_no_temporary(tmp_path):
    document = {"a": 1.5, "b": [1, None], "c": "x"}
    target = write_json(tmp_path / "new" / "result.json", document)
    assert target == tmp_path / "new" / "result.json"
    assert json.loads(target.read_text()) == document
    assert target.read_text().endswith("}\n")
    assert [p.name for p in target.parent.iterdir()] == ["result.json"]
    with pytest.raises(TypeError):  # not JSON: the old file stays as it was
        write_json(target, {"bad": object()})
    assert json.loads(target.read_text()) == document
    assert [p.name for p in target.parent.iterdir()] == ["result.json"]


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_atomic_output_gets_the_mode_of_an_ordinary_file(tmp_path, umask):
    previous = os.umask(umask)
    try:
        with atomic_output_path(tmp_path / "result.txt") as temporary:
            temporary.write_text("new")
        (tmp_path / "ordinary.txt").write_text("new")
    finally:
        os.umask(previous)
    mode = stat.S_IMODE((tmp_path / "result.txt").stat().st_mode)
    assert mode == 0o666 & ~umask == stat.S_IMODE((tmp_path / "ordinary.txt").stat().st_mode)


def test_provenance_record_is_complete():
    record = provenance({"phi_deg": 65.0}, seed=7)
    assert set(record) == {
        "mcepm_version",
        "git_revision",
        "created_utc",
        "python",
        "parameters",
        "seed",
    }
    assert json.loads(record["parameters"]) == {"phi_deg": 65.0}
    assert record["seed"] == "7" and record["git_revision"]


def test_fig1_maps_follow_the_theory():
    parameters = dict(fig1_far_fields.PARAMETERS, pixels=201)
    maps = fig1_far_fields.far_field_maps(parameters)
    assert maps["dfy"].shape == (201, 201)
    # Along the theta_max ray the yield perturbation is larger than at neighbouring angles.
    radius = 0.5
    angles = np.radians(theta_max(parameters["phi_deg"]) + np.array([-10.0, 0.0, 10.0]))
    axis = maps["x"]
    picks = [
        maps["dfy"][
            np.argmin(abs(axis - radius * np.sin(a))), np.argmin(abs(axis - radius * np.cos(a)))
        ]
        for a in angles
    ]
    assert picks[1] > picks[0] and picks[1] > picks[2]


def test_fig1_script_writes_pdf_and_png_with_provenance(tmp_path):
    written = fig1_far_fields.main(["--out", str(tmp_path)])
    assert sorted(p.name for p in written) == ["fig1_far_fields.pdf", "fig1_far_fields.png"]
    for path in written:
        assert path.stat().st_size > 10_000
    png = Image.open(tmp_path / "fig1_far_fields.png")
    assert png.info["mcepm_version"] and json.loads(png.info["parameters"])["phi_deg"] == 65.0
    assert (tmp_path / "fig1_far_fields.pdf").read_bytes().startswith(b"%PDF")
