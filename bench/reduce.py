"""Benchmark of the numerical core: reduce 10,000 plates in one process.

    .venv/bin/python bench/reduce.py [--plates 10000]
    .venv/bin/python bench/reduce.py --smoke     # 200 plates: a second

Plates are the seed plate 1A with every r perturbed by a seeded 1-micrometre
noise, so no two are alike. Prints plates per second and the median
microseconds per plate of ``reduce_plate``, then of ``reduce_plate`` plus
``to_dict`` (what a stored Reduction needs) and of reading both CSV files
and reducing (what an upload needs). Every plate must reduce to a CFL within 10 um of the
seed plate's own. Run by hand, never by the test suite.
"""

import argparse
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scratch import parse  # noqa: E402

from calibration.reduction import read_calibrator, read_rtable, reduce_plate  # noqa: E402

SEED = ROOT / "calibration" / "demo" / "seed-plate-1A"


def synthetic_plates(calibrator, count, rng):
    seed = [read_rtable(SEED / name, calibrator) for name in ("I-II.csv", "III-IV.csv")]
    plates = []
    for _ in range(count):
        plates.append([
            replace(
                table,
                r_first_mm=tuple((np.array(table.r_first_mm) + rng.normal(0, 0.001, 6)).tolist()),
                r_second_mm=tuple((np.array(table.r_second_mm) + rng.normal(0, 0.001, 6)).tolist()),
            )
            for table in seed
        ])
    return plates


def timed(label, count, work):
    durations = []
    start = time.perf_counter()
    for i in range(count):
        t0 = time.perf_counter_ns()
        work(i)
        durations.append(time.perf_counter_ns() - t0)
    elapsed = time.perf_counter() - start
    median_us = statistics.median(durations) / 1000
    print(f"{label:<34} {count / elapsed:>9,.0f} plates/s   median {median_us:7.1f} us/plate")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plates", type=int, default=10_000)
    count = parse(parser, plates=200).plates
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core
    calibrator = read_calibrator(SEED / "calibrator.csv")
    plates = synthetic_plates(calibrator, count, np.random.default_rng(1956))
    files = [(SEED / name).read_bytes() for name in ("I-II.csv", "III-IV.csv")]
    seed = [read_rtable(SEED / name, calibrator) for name in ("I-II.csv", "III-IV.csv")]
    seed_cfl = reduce_plate(calibrator, seed).cfl_mm  # and the calibrator's memo warmed, as a long audit run would

    print(f"{count} plates, one process on one core, numpy {np.__version__}")
    timed("reduce_plate", count, lambda i: reduce_plate(calibrator, plates[i]))
    timed("reduce_plate + to_dict", count, lambda i: reduce_plate(calibrator, plates[i]).to_dict())
    timed("read 2 CSV files + reduce_plate", count // 10, lambda i: reduce_plate(
        calibrator, [read_rtable(data, calibrator, name=f"{i}.csv") for data in files]))
    off = max(abs(reduce_plate(calibrator, plate).cfl_mm - seed_cfl) for plate in plates)
    print(f"CFLs within {off * 1000:.1f} um of the seed plate's {seed_cfl:.3f} mm")
    assert off < 0.010, f"a plate's CFL is {off * 1000:.1f} um from the seed's"


if __name__ == "__main__":
    main()
