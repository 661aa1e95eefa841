"""Export snapshots and active sites for visualisation: VTK/XDMF (meshio, ParaView) and extended
XYZ (OVITO, which made the paper's movie).

The periodic mesh is written *unfolded*: every triangle gets its own three vertices at
``nodes[triangles] + shifts * (lx, ly)``, so elements that cross the periodic boundary are drawn
whole (they stick out of the box by less than one element) and per-element fields are cell data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mcepm.common import atomic_output_path, provenance
from mcepm.sim.material import stress_invariants

VTK_SUFFIXES = (".vtu", ".vtk", ".xdmf")


def _unfolded_points(mesh: dict) -> tuple[np.ndarray, np.ndarray]:
    box = np.array([mesh["lx"], mesh["ly"]])
    corners = mesh["nodes"][mesh["triangles"]] + mesh["shifts"] * box  # (n_el, 3, 2)
    n_el = corners.shape[0]
    points = np.concatenate([corners.reshape(-1, 2), np.zeros((3 * n_el, 1))], axis=1)
    return points, np.arange(3 * n_el).reshape(n_el, 3)


def snapshot_fields(snapshot: dict) -> dict[str, np.ndarray]:
    """Per-element fields ``(n_el,)`` of a snapshot: p, sigma, sigma_xy, tau_m, cohesion, active,
    plastic_strain, event_count."""
    pressure, sigma, sigma_xy, tau_m = stress_invariants(snapshot["stress"])
    return {
        "p": pressure,
        "sigma": sigma,
        "sigma_xy": sigma_xy,
        "tau_m": tau_m,
        "cohesion": snapshot["cohesion"],
        "active": snapshot["active"].astype(np.int8),
        "plastic_strain": snapshot["plastic_strain"],
        "event_count": snapshot["event_count"],
    }


def write_mesh_fields(path: str | Path, mesh: dict, fields: dict[str, np.ndarray]) -> Path:
    """Write the unfolded mesh with per-element ``fields`` (each ``(n_el,)``) as .vtu/.vtk/.xdmf."""
    import meshio

    path = Path(path)
    if path.suffix not in VTK_SUFFIXES:
        raise ValueError(f"path must end in one of {VTK_SUFFIXES}, got {path.name!r}")
    points, cells = _unfolded_points(mesh)
    cell_data = {name: [np.asarray(values)] for name, values in fields.items()}
    with atomic_output_path(path) as temporary:
        meshio.write(
            temporary,
            meshio.Mesh(points, [("triangle", cells)], cell_data=cell_data),
            file_format="xdmf" if path.suffix == ".xdmf" else None,
        )
        if path.suffix == ".xdmf":  # meshio writes heavy data next to the .xdmf: keep its name
            heavy = temporary.with_suffix(".h5")
            if heavy.exists():
                target = path.with_suffix(".h5")
                heavy.replace(target)
                temporary.write_text(temporary.read_text().replace(heavy.name, target.name))
    return path


def write_extxyz(
    path: str | Path, frames: list[dict], *, box: tuple[float, float], metadata: dict | None = None
) -> Path:
    """Extended XYZ (OVITO): one frame per dict with ``positions (k, 2)``, optional per-site
    ``properties`` (name -> ``(k,)`` real or integer arrays) and ``info`` (name -> scalar).

    Each frame's comment line carries ``Lattice`` (the periodic box, unit thickness in z),
    ``Properties``, ``pbc="T T F"``, the frame's info and, if given, ``metadata`` (e.g. provenance).
    """
    lx, ly = box
    lines = []
    for frame in frames:
        positions = np.asarray(frame["positions"], dtype=float).reshape(-1, 2)
        properties = frame.get("properties", {})
        spec = ["species:S:1", "pos:R:3"]
        columns = []
        for name, values in properties.items():
            values = np.asarray(values)
            kind = "I" if np.issubdtype(values.dtype, np.integer) or values.dtype == bool else "R"
            spec.append(f"{name}:{kind}:1")
            columns.append(values.astype(int) if kind == "I" else values)
        info = {**(metadata or {}), **frame.get("info", {})}
        info_text = " ".join(f'{key}="{value}"' for key, value in info.items())
        lines.append(str(len(positions)))
        lines.append(
            f'Lattice="{lx} 0.0 0.0 0.0 {ly} 0.0 0.0 0.0 1.0" Properties={":".join(spec)} '
            f'pbc="T T F" {info_text}'.rstrip()
        )
        for index, (x, y) in enumerate(positions):
            extra = " ".join(f"{column[index]}" for column in columns)
            lines.append(f"E {x:.8f} {y:.8f} 0.0 {extra}".rstrip())
    with atomic_output_path(path) as temporary:
        temporary.write_text("\n".join(lines) + "\n")
    return Path(path)


def active_site_frames(run, *, strain_bins: np.ndarray) -> list[dict]:
    """Frames of event-start sites per strain bin ``[bins[i], bins[i+1])`` of a :class:`RunFile`
    (the paper's activity maps); properties: element id, tension flag; info: bin edges."""
    records = run.records
    centroids = run.mesh["centroids"]
    frames = []
    for low, high in zip(strain_bins[:-1], strain_bins[1:], strict=True):
        chosen = (records["start_strain"] >= low) & (records["start_strain"] < high)
        elements = records["start_element"][chosen]
        frames.append(
            {
                "positions": centroids[elements],
                "properties": {
                    "element": elements.astype(np.int64),
                    "tension": records["start_tension"][chosen],
                },
                "info": {"strain_low": float(low), "strain_high": float(high)},
            }
        )
    return frames


def export_metadata(run) -> dict:
    """Provenance of the exporting code plus the run's own parameters and revision."""
    record = provenance(run.parameters.to_dict(), run.parameters.seed)
    record["run_git_revision"] = run.attributes.get("git_revision", "unknown")
    record.pop("parameters")  # long JSON: keep the comment line short; the run file has it
    return record
