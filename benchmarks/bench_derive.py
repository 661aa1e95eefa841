"""Wall time of each step of the derivation chain (``mcepm theory derive``).

Runs the steps of :data:`mcepm.theory.derivation.STEPS` in order in this fresh process (later steps
reuse what earlier ones derived, as the CLI does) and prints each step's seconds and whether its
checks hold, then the total including the imports.

Usage: python benchmarks/bench_derive.py
"""

from __future__ import annotations

import os
import time


def main():
    start = time.perf_counter()
    from mcepm.theory import derivation

    imported = time.perf_counter() - start
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"{imported:7.2f} s  imports")
    for build in derivation.STEPS:
        begin = time.perf_counter()
        step = build()
        print(
            f"{time.perf_counter() - begin:7.2f} s  {'ok  ' if step.passed else 'FAIL'}"
            f"  {step.title[:72]}",
            flush=True,
        )
    print(f"{time.perf_counter() - start:7.2f} s  total")


if __name__ == "__main__":
    main()
