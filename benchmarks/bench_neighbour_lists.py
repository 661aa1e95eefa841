"""The near-field backends' neighbour lists: the compiled cell list against the k-d tree.

For each ``--n``: the model's periodic mesh (``build_mesh``, seed 1) and ``R = --radius h``. In one
process, each measured once after a warm-up on a small mesh (numba's compile or cache load, the
imports): the lists of :func:`mcepm.sim.neighbour_lists.neighbour_lists` (compiled cell list)
and of its twin ``cKDTree.query_ball_point`` (the lists ``near_pairs`` built before; the tree's
construction included in both, as ``NearFieldResponse`` builds it for its nearest elements
anyway), and the continuum backend's near weights from the compiled pair distances in chunks
against the ``(pairs, 2)`` separations. The arrays are checked equal, bit for bit.

Memory: the peak resident set above the one before each step, sampled every millisecond by a
thread reading ``/proc/self/statm`` (both the compiled loops and the tree's query release the
interpreter's lock), so that allocations numba makes outside Python's allocator count too, after
``malloc_trim`` has returned what the steps before freed;
``ru_maxrss`` of the process after all steps is printed as a check on the largest peak. The compiled
lists run first, so a peak of the tree's that is the largest shows in ``ru_maxrss`` as well.

Usage: python benchmarks/bench_neighbour_lists.py [--n 160] [--radius 8]
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import os
import resource
import threading
import time

import numpy as np

from mcepm.sim import neighbour_lists
from mcepm.sim.far_grid import nearest_image, taper
from mcepm.sim.model import build_mesh
from mcepm.sim.near_field import centroid_tree, near_weights
from mcepm.sim.parameters import MeshParameters, RunParameters

PAGE = os.sysconf("SC_PAGE_SIZE")
LIBC = ctypes.CDLL("libc.so.6")


def release_freed() -> None:
    """Collect garbage and hand the C allocator's free memory back (``malloc_trim``), so that
    the next step's peak is not hidden by reuse of what an earlier step freed."""
    gc.collect()
    LIBC.malloc_trim(0)


def resident() -> int:
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * PAGE


def measured(function):
    """``(result, seconds, peak resident bytes above the start)`` of ``function()``."""
    release_freed()
    start_rss = resident()
    peak = [start_rss]
    done = threading.Event()

    def sample():
        while not done.is_set():
            peak[0] = max(peak[0], resident())
            time.sleep(0.001)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    start = time.perf_counter()
    result = function()
    seconds = time.perf_counter() - start
    done.set()
    sampler.join()
    return result, seconds, max(peak[0], resident()) - start_rss


def old_weights(mesh, offsets, indices, radius):
    """The continuum backend's near weights as computed before: ``(pairs, 2)`` separations."""
    centroids = mesh.centroids()
    sources = np.repeat(np.arange(mesh.n_el), np.diff(offsets))
    separation = centroids[indices] - centroids[sources]
    separation[:, 0] = nearest_image(separation[:, 0], mesh.lx)
    separation[:, 1] = nearest_image(separation[:, 1], mesh.ly)
    return (1.0 - taper(np.hypot(*separation.T), radius)).astype(np.float32)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[160])
    parser.add_argument("--radius", type=float, default=8.0, help="R in units of h")
    arguments = parser.parse_args(argv)
    if neighbour_lists.numba is None:
        raise SystemExit("the compiled lists need numba")

    def compiled(mesh, radius):
        tree = centroid_tree(mesh)
        box = (mesh.lx, mesh.ly)
        lx, ly, periodic = neighbour_lists._box(box)
        return neighbour_lists._neighbour_lists_numba(tree[1], radius, lx, ly, periodic)

    def kd_tree(mesh, radius):
        tree = centroid_tree(mesh)
        return neighbour_lists._neighbour_lists_tree(tree[1], radius, tree=tree[0])

    small = build_mesh(RunParameters(mesh=MeshParameters(n=16), seed=1))
    _, warm_s, _ = measured(lambda: compiled(small, arguments.radius * small.h))
    near_weights(small, *kd_tree(small, 2 * small.h), 2 * small.h)
    print(f"warm-up (numba compile or cache load, n = 16): {warm_s:.2f} s")
    print("   n   n_el      pairs  step                            seconds  peak RSS MiB")
    for n in arguments.n:
        mesh = build_mesh(RunParameters(mesh=MeshParameters(n=n), seed=1))
        radius = arguments.radius * mesh.h
        new, new_s, new_rss = measured(lambda mesh=mesh, radius=radius: compiled(mesh, radius))
        old, old_s, old_rss = measured(lambda mesh=mesh, radius=radius: kd_tree(mesh, radius))
        same = np.array_equal(new[0], old[0]) and np.array_equal(new[1], old[1])
        del old
        weights, weights_s, weights_rss = measured(
            lambda mesh=mesh, radius=radius, new=new: near_weights(mesh, *new, radius)
        )
        before, before_s, before_rss = measured(
            lambda mesh=mesh, radius=radius, new=new: old_weights(mesh, *new, radius)
        )
        same_weights = np.array_equal(weights.view(np.int32), before.view(np.int32))
        pairs = new[1].size
        rows = (
            ("lists, compiled cell list", new_s, new_rss),
            ("lists, cKDTree + Python lists", old_s, old_rss),
            ("weights, pair distances", weights_s, weights_rss),
            ("weights, (pairs, 2) separations", before_s, before_rss),
        )
        for label, seconds, rss in rows:
            mib = rss / 2**20
            print(f"{n:4d} {mesh.n_el:6d} {pairs:10d}  {label:32s} {seconds:7.2f}  {mib:10.0f}")
        print(
            f"     output: {(new[0].nbytes + new[1].nbytes) / 2**20:.0f} MiB of lists, "
            f"{weights.nbytes / 2**20:.0f} MiB of weights; lists equal: {same}, "
            f"weights bit-identical: {same_weights}"
        )
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10  # KiB on Linux
    print(f"ru_maxrss of the process: {maxrss:.0f} MiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
