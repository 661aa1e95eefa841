"""Far field of the named approximate backends: the periodic continuum Eshelby kernel
(:mod:`mcepm.sim.periodic_kernel`) against the exact finite-element response columns.

For each ``--n`` (paper preset: p = 8, phi = 65, stress drop delta = 0.3) the response columns of
``--sources`` random elements (``numpy.random.default_rng(--seed)``) are computed exactly and
compared, at every element whose centroid is at least ``R`` from the source's (nearest image), with
the kernel at the same centroids for a point source of the element's area. ``R`` in {4, 8, 16} h.

Printed per ``n`` and ``R`` (columns of both shear modes, all three Voigt components):

* ``max err / tau_y`` and ``rms err / tau_y``: the stress error over all elements beyond ``R``
  caused by one event that drops its element's stress by ``delta tau_y`` (the column scaled so that
  the source's own axial-shear drop is ``delta tau_y``), relative to the local strength
  ``tau_y = c cos phi + p sin phi``: what an event's far field gets wrong, in the unit that decides
  yielding;
* ``ring rms rel``: on the ring ``[R, 1.25 R)``, the RMS error relative to the RMS field there, and
  ``ring bias rel`` the ring-mean error (systematic part) relative to the same;
* ``near share``: the fraction of elements within ``R`` (the part of a column that the backend
  would still store exactly).

``--harmonics`` prints instead the systematic part by angle: the mean over the sources of the
axial-shear mode's change of ``sigma = (s_xx - s_yy) / 2`` times ``r^2 / a`` (what loads an element
aligned with the source), on the rings [6, 12), [12, 24) and [24, 40) h, binned in 24 angles of
the separation and fitted with the harmonics 1, cos 2theta, sin 2theta, cos 4theta, sin 4theta; for
the finite-element columns and the kernel, relative to the kernel's largest binned value. A
difference in the cos 4theta term would tilt or sharpen the lobes that select band angles.

``--corrections`` asks whether that scatter is a property of the source or of the target that a
kernel could carry per element: on the rings [12, 24) and [24, 40) h, the RMS error of the kernel
relative to the field (both shear modes, the held-out half of the sources) as it is
("nominal"), after a least-squares fit per
source of its two modes' mixing and a shift of its position ("source fitted": six coefficients a
mode, on the source's own column, so an upper bound of what they can do), and after a shift of
each target's sampling point fitted on half the sources and tested on the others ("target
offsets, held out").

Usage: python benchmarks/bench_far_field.py [--n 32 48 64 80] [--sources 16] [--seed 0]
       [--harmonics | --corrections]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from mcepm.sim.model import build_model
from mcepm.sim.parameters import preset
from mcepm.sim.periodic_kernel import periodic_eshelby_kernel

RADII_H = (4.0, 8.0, 16.0)


def measure(n: int, sources: int, rng: np.random.Generator) -> list[dict]:
    parameters = preset("paper", mesh__n=n)
    model = build_model(parameters)
    mesh, response = model.mesh, model.response
    material, pressure = parameters.material, parameters.loading.pressure
    phi = math.radians(material.phi_deg)
    tau_y = material.cohesion_mean * math.cos(phi) + pressure * math.sin(phi)
    kernel = periodic_eshelby_kernel(model.problem.moduli, mesh.lx, mesh.ly, volumetric=False)
    centroids = mesh.centroids()
    rows = {
        radius: {"max": [], "rms_sq": [], "ring_rms": [], "ring_bias": [], "near": []}
        for radius in RADII_H
    }
    for source in rng.choice(mesh.n_el, sources, replace=False).tolist():
        column = response.column(source).astype(float)  # (2 modes, 3, n_el)
        own_drop = abs(column[0, 0, source] - column[0, 1, source]) / 2
        per_event = material.stress_drop * tau_y / own_drop  # mode amplitude of one event
        offset = centroids - centroids[source]
        offset -= np.round(offset / mesh.box) * mesh.box
        radius_h = np.hypot(offset[:, 0], offset[:, 1]) / mesh.h
        for radius in RADII_H:
            far = radius_h >= radius
            ours = kernel.response(centroids[far], centroids[source], model.areas[source])
            error = (column[:, :, far] - ours) * per_event
            ring = radius_h[far] < 1.25 * radius
            field = column[:, :, far][:, :, ring] * per_event
            ring_scale = math.sqrt(float(np.mean(field**2)))
            row = rows[radius]
            row["max"].append(float(np.abs(error).max()) / tau_y)
            row["rms_sq"].append(float(np.mean(error**2)) / tau_y**2)
            row["ring_rms"].append(math.sqrt(float(np.mean(error[:, :, ring] ** 2))) / ring_scale)
            row["ring_bias"].append(
                float(np.abs(error[:, :, ring].mean(axis=2)).max()) / ring_scale
            )
            row["near"].append(1.0 - float(far.mean()))
    return [
        {
            "n": n,
            "radius_h": radius,
            "max": max(row["max"]),
            "rms": math.sqrt(float(np.mean(row["rms_sq"]))),
            "ring_rms": float(np.mean(row["ring_rms"])),
            "ring_bias": float(np.mean(row["ring_bias"])),
            "near": float(np.mean(row["near"])),
        }
        for radius, row in rows.items()
    ]


#: Rings of ``--harmonics`` in mesh spacings, and its angle bins over [0, 180) deg.
HARMONIC_RINGS_H = ((6.0, 12.0), (12.0, 24.0), (24.0, 40.0))
HARMONIC_BINS = 24


def harmonics(n: int, sources: int, rng: np.random.Generator) -> list[dict]:
    """``--harmonics`` (module docstring): per ring ``{"ring", "fe", "kernel"}`` with the five
    fitted coefficients of each, relative to the kernel's largest binned mean."""
    model = build_model(preset("paper", mesh__n=n))
    mesh, response = model.mesh, model.response
    kernel = periodic_eshelby_kernel(model.problem.moduli, mesh.lx, mesh.ly, volumetric=False)
    centroids = mesh.centroids()
    sums = {ring: np.zeros((3, HARMONIC_BINS)) for ring in HARMONIC_RINGS_H}  # fe, kernel, count
    for source in rng.choice(mesh.n_el, sources, replace=False).tolist():
        column = response.column(source).astype(float)[0]  # axial-shear mode, (3, n_el)
        offset = centroids - centroids[source]
        offset -= np.round(offset / mesh.box) * mesh.box
        radius_h = np.hypot(offset[:, 0], offset[:, 1]) / mesh.h
        theta = np.mod(np.arctan2(offset[:, 1], offset[:, 0]), np.pi)
        bins = np.minimum((theta / np.pi * HARMONIC_BINS).astype(int), HARMONIC_BINS - 1)
        weight = (radius_h * mesh.h) ** 2 / model.areas[source]
        for (low, high), total in sums.items():
            ring = (radius_h >= low) & (radius_h < high)
            ours = kernel.response(centroids[ring], centroids[source], model.areas[source])[0]
            np.add.at(
                total[0], bins[ring], 0.5 * (column[0, ring] - column[1, ring]) * weight[ring]
            )
            np.add.at(total[1], bins[ring], 0.5 * (ours[0] - ours[1]) * weight[ring])
            np.add.at(total[2], bins[ring], 1.0)
    angles = np.pi * (np.arange(HARMONIC_BINS) + 0.5) / HARMONIC_BINS
    basis = np.stack(
        [np.ones_like(angles), np.cos(2 * angles), np.sin(2 * angles)]
        + [np.cos(4 * angles), np.sin(4 * angles)],
        axis=1,
    )
    rows = []
    for ring, total in sums.items():
        fe, ours = total[0] / total[2], total[1] / total[2]
        scale = float(np.abs(ours).max())
        fit = [np.linalg.lstsq(basis, values, rcond=None)[0] / scale for values in (fe, ours)]
        rows.append({"ring": ring, "fe": fit[0], "kernel": fit[1]})
    return rows


#: Rings of ``--corrections`` in mesh spacings.
CORRECTION_RINGS_H = ((12.0, 24.0), (24.0, 40.0))


def corrections(n: int, sources: int, rng: np.random.Generator) -> dict:
    """``--corrections`` (module docstring): ``{ring: {"nominal", "source fitted", "target
    offsets, held out"}}``, medians over the (held-out) sources and modes of the relative RMS
    error, and ``"offset_h"``, the median fitted target offset in mesh spacings."""
    model = build_model(preset("paper", mesh__n=n))
    mesh, response = model.mesh, model.response
    kernel = periodic_eshelby_kernel(model.problem.moduli, mesh.lx, mesh.ly, volumetric=False)
    centroids, h = mesh.centroids(), mesh.h
    step = 0.05 * h  # central differences of the kernel
    samples = []
    for source in rng.choice(mesh.n_el, sources, replace=False).tolist():
        offset = centroids - centroids[source]
        offset -= np.round(offset / mesh.box) * mesh.box
        radius_h = np.hypot(offset[:, 0], offset[:, 1]) / h
        targets = np.flatnonzero((radius_h >= 12.0) & (radius_h < 40.0))
        area = model.areas[source]
        dx, dy = offset[targets, 0], offset[targets, 1]

        def field(x, y, area=area):
            return area * kernel.stress(x, y)  # (2 modes, 3, m)

        samples.append(
            {
                "targets": targets,
                "radius_h": radius_h[targets],
                "fe": response.column(source).astype(float)[:, :, targets],
                "kernel": field(dx, dy),
                "d_x": (field(dx + step, dy) - field(dx - step, dy)) / (2 * step),
                "d_y": (field(dx, dy + step) - field(dx, dy - step)) / (2 * step),
            }
        )
    train = samples[: sources // 2]  # the rest test the offsets
    # the target offsets b_e minimising |fe - kernel - b . grad kernel|^2 over the training sources
    normal = np.zeros((mesh.n_el, 2, 2))
    right = np.zeros((mesh.n_el, 2))
    for sample in train:
        targets = sample["targets"]
        residual = (sample["fe"] - sample["kernel"]).reshape(-1, targets.size)
        g_x = sample["d_x"].reshape(-1, targets.size)
        g_y = sample["d_y"].reshape(-1, targets.size)
        for i, a in enumerate((g_x, g_y)):
            right[targets, i] += (a * residual).sum(0)
            for j, b in enumerate((g_x, g_y)):
                normal[targets, i, j] += (a * b).sum(0)
    fitted = np.linalg.det(normal) > 0
    offsets = np.zeros((mesh.n_el, 2))
    offsets[fitted] = np.linalg.solve(normal[fitted], right[fitted][..., None])[..., 0]
    result: dict = {"offset_h": float(np.median(np.hypot(*offsets[fitted].T)) / h)}
    for low, high in CORRECTION_RINGS_H:
        errors: dict[str, list[float]] = {
            "nominal": [],
            "source fitted": [],
            "target offsets, held out": [],
        }
        for index, sample in enumerate(samples):
            ring = (sample["radius_h"] >= low) & (sample["radius_h"] < high)
            fe, ours = sample["fe"], sample["kernel"]
            basis = [ours[0], ours[1]] + [sample[d][m] for m in range(2) for d in ("d_x", "d_y")]
            matrix = np.stack([b.ravel() for b in basis], axis=1)
            for mode in range(2):
                scale = float(np.mean(fe[mode][:, ring] ** 2))

                def relative(model_field, fe=fe, mode=mode, ring=ring, scale=scale):
                    return math.sqrt(float(np.mean((fe[mode] - model_field)[:, ring] ** 2)) / scale)

                if index < len(train):
                    continue  # every column on the held-out sources only
                coefficients = np.linalg.lstsq(matrix, fe[mode].ravel(), rcond=None)[0]
                errors["nominal"].append(relative(ours[mode]))
                errors["source fitted"].append(relative((matrix @ coefficients).reshape(3, -1)))
                shifted = ours[mode] + sum(
                    offsets[sample["targets"], i] * sample[d][mode]
                    for i, d in enumerate(("d_x", "d_y"))
                )
                errors["target offsets, held out"].append(relative(shifted))
        result[(low, high)] = {key: float(np.median(value)) for key, value in errors.items()}
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[32, 48, 64, 80])
    parser.add_argument("--sources", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--harmonics", action="store_true", help="the systematic part by angle")
    parser.add_argument(
        "--corrections", action="store_true", help="per-element corrections of the scatter"
    )
    arguments = parser.parse_args(argv)
    rng = np.random.default_rng(arguments.seed)
    if arguments.corrections:
        print("   n  ring/h     nominal  source fitted  target offsets, held out  offset/h")
        for n in arguments.n:
            result = corrections(n, arguments.sources, rng)
            for low, high in CORRECTION_RINGS_H:
                row = result[(low, high)]
                print(
                    f"{n:4d}  [{low:2.0f}, {high:2.0f})  {row['nominal']:8.4f}  "
                    f"{row['source fitted']:13.4f}  {row['target offsets, held out']:24.4f}"
                    f"  {result['offset_h']:8.3f}"
                )
        return
    if arguments.harmonics:
        print("   n  ring/h     field   1        cos2     sin2     cos4     sin4")
        for n in arguments.n:
            for row in harmonics(n, arguments.sources, rng):
                low, high = row["ring"]
                for name in ("fe", "kernel"):
                    cells = " ".join(f"{value:+.4f}" for value in row[name])
                    print(f"{n:4d}  [{low:2.0f}, {high:2.0f})  {name:>6}  {cells}")
        return
    print("   n  R/h  max err/tau_y  rms err/tau_y  ring rms rel  ring bias rel  near share   s")
    for n in arguments.n:
        start = time.perf_counter()
        rows = measure(n, arguments.sources, rng)
        seconds = time.perf_counter() - start
        for row in rows:
            print(
                f"{row['n']:4d} {row['radius_h']:4.0f}  {row['max']:13.2e}  {row['rms']:13.2e}"
                f"  {row['ring_rms']:12.3f}  {row['ring_bias']:13.3f}  {row['near']:10.4f}"
                f"  {seconds:4.0f}"
            )


if __name__ == "__main__":
    main()
