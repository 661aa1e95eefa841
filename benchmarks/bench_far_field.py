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

Usage: python benchmarks/bench_far_field.py [--n 32 48 64 80] [--sources 16] [--seed 0]
       [--harmonics]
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[32, 48, 64, 80])
    parser.add_argument("--sources", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--harmonics", action="store_true", help="the systematic part by angle")
    arguments = parser.parse_args(argv)
    rng = np.random.default_rng(arguments.seed)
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
