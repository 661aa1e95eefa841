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

Usage: python benchmarks/bench_far_field.py [--n 32 48 64 80] [--sources 16] [--seed 0]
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[32, 48, 64, 80])
    parser.add_argument("--sources", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    arguments = parser.parse_args(argv)
    rng = np.random.default_rng(arguments.seed)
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
