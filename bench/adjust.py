"""Benchmark of the calibration adjustment (METHOD.md part 2): speed and coverage.

    .venv/bin/python bench/adjust.py [--repeats 200] [--calibrations 1000] [--cases NAME ...] [--seed-offset 0]
    .venv/bin/python bench/adjust.py --smoke     # 5 repeats, 20 calibrations per case: seconds

1. Speed: ``adjust_calibration`` on the seed's two plates (1A at 0 degrees, 2B at 180) with
   every term (the F test and its 2-theta term, tip repeatability and domes as parameters,
   scale, temperature, decentring) and the full uncertainty, budget and document, one process
   pinned to one core; median and 90th percentile in milliseconds (target: 0.3 s median).
2. Coverage: the simulations of tests/reduction/test_adjustment.py, each case over
   ``--calibrations`` noisy calibrations (exact 3-D forward model; r noise 2 um, calibrated
   angles off by their 1" and shared by the plates, central-image pointing errors 1 um, marks
   1 um), with what r cannot see drawn at its stated size: a 5 um dome per plate, a 5 ppm
   scale, a 10" change of tip between the plates, and one orientation. Prints, per quantity,
   the fraction of 95 % intervals holding the truth (target 93-97 %), the mean error in
   standard uncertainties (target under 0.25) and the mean of its square (target 1 within
   3 sqrt(2/1000)), and how often data snooping named a reading (at most 5 %). A figure outside
   its target is flagged; at the suite's size and seeds (1,000, offset 0: the draws
   tests/reduction/test_adjustment.py checks) a flag fails the run, elsewhere (another offset,
   or a smoke run too small to judge coverage) it is only shown. Run by hand, never by the suite.
"""

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scratch import parse  # noqa: E402

from calibration.reduction import adjust_calibration, read_calibrator, read_rtable  # noqa: E402
from tests.reduction.test_adjustment import (  # noqa: E402
    CALIBRATIONS,
    COVERAGE_CASES,
    COVERAGE_WINDOW,
    READINGS_NAMED,
    Z2_WINDOW,
    coverage,
)

DEMO = ROOT / "calibration" / "demo"
EVERY_TERM = {"scale_ppm": 1.0, "flatness_mm": 0.002, "platen_flatness_mm": 0.002, "u_tip_repeat_deg": 2.0 / 3600,
              "temperature_c": 21.0,
              "u_temperature_c": 0.5, "expansion_ppm_per_k": -2.0, "decentring_mm": 0.002}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--calibrations", type=int, default=1000)
    parser.add_argument("--cases", nargs="*", default=list(COVERAGE_CASES), help="coverage cases (default: all)")
    parser.add_argument("--seed-offset", type=int, default=0,
                        help="added to each case's seed: independent draws from those the suite checks")
    args = parse(parser, repeats=5, calibrations=20)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    calibrator = read_calibrator(DEMO / "seed-plate-1A" / "calibrator.csv")
    plates = [(orientation, [read_rtable(DEMO / folder / name, calibrator) for name in ("I-II.csv", "III-IV.csv")])
              for orientation, folder in ((0.0, "seed-plate-1A"), (180.0, "seed-plate-2B"))]
    for label, options in (("radial terms and the lab's u only", {"asymmetry": "never"}),
                           ("every term", EVERY_TERM)):
        adjust_calibration(calibrator, plates, **options)  # warm up
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            adjust_calibration(calibrator, plates, **options).to_dict()
            times.append(time.perf_counter() - start)
        times.sort()
        print(f"adjust_calibration, 1A + 2B, {label}: median {statistics.median(times) * 1000:.1f} ms, "
              f"90th percentile {times[int(0.9 * len(times))] * 1000:.1f} ms ({args.repeats} runs, one core)")
    flags = 0
    for case in args.cases:
        seed, options = COVERAGE_CASES[case]
        seed += args.seed_offset
        start = time.perf_counter()
        result = coverage(calibrator, seed, args.calibrations, **options)
        print(f"\ncoverage, {case}, over {args.calibrations} calibrations (seed {seed}, "
              f"{time.perf_counter() - start:.0f} s):")
        print(f"  {'quantity':<30}{'covered':>9}{'mean z':>9}{'mean z2':>9}")
        named = result.pop(READINGS_NAMED)
        for name, (covered, mean_z, mean_z2) in result.items():
            outside = [what for what, ok in (
                ("covered outside 93-97 %", COVERAGE_WINDOW[0] <= covered <= COVERAGE_WINDOW[1]),
                ("|mean z| over 0.25", abs(mean_z) < 0.25),
                ("mean z2 outside its window", Z2_WINDOW[0] <= mean_z2 <= Z2_WINDOW[1])) if not ok]
            flags += len(outside)
            print(f"  {name:<30}{covered * 100:8.1f}%{mean_z:+9.3f}{mean_z2:9.3f}   {', '.join(outside)}".rstrip())
        flags += named > 0.05
        print(f"  a reading named by data snooping in {named:.1%} of them" + ("   over 5 %" if named > 0.05 else ""))
    judged = args.calibrations == CALIBRATIONS and args.seed_offset == 0
    if args.cases:
        print(f"\n{flags} figures outside their targets" + (
            "" if judged else f" (shown, not judged: the targets are for the suite's {CALIBRATIONS:,} calibrations "
                              "at offset 0)"))
    if flags and judged:
        sys.exit(1)

if __name__ == "__main__":
    main()
