"""``manage.py reduce``: reduce one plate from its r-tables, without the database.

    python manage.py reduce --calibrator calibrator.csv I-II.csv III-IV.csv
    python manage.py reduce --calibrator calibrator.csv --json I-II.csv III-IV.csv

Bad input prints one line ``FILE:LINE: reason`` on stderr and exits with 2.
"""

import argparse
import json
import math
import sys

from django.core.management.base import BaseCommand

from calibration import reduction as core
from calibration.reduction.text_tables import cell, row, table5_lines, table8_lines

EXIT_BAD_INPUT = 2


class Command(BaseCommand):
    help = "Reduce one plate by the NBS method (Washer 1956) from one r-table per diameter."
    # Files in, text out: no database, so no checks of it either.
    requires_system_checks = []

    def add_arguments(self, parser):
        parser.add_argument("rtables", nargs="+", metavar="RTABLE", help="one r-table (CSV or XLSX) per diameter")
        parser.add_argument("--calibrator", required=True, metavar="FILE", help="the calibrator file (CSV or XLSX)")
        parser.add_argument("--orientation", type=_finite, default=0.0, metavar="DEG",
                            help="rotation of the camera about its axis (plate 1A: 0, 2B: 180)")
        parser.add_argument("--fit-min-deg", type=_finite, default=core.DEFAULT_FIT_MIN_DEG, metavar="DEG",
                            help="nominal angles at or above this are fit angles (default 20)")
        parser.add_argument("--cfl", choices=core.CFL_CRITERIA, default=core.DEFAULT_CFL_CRITERION,
                            help="criterion for the calibrated focal length (default balanced)")
        parser.add_argument("--json", action="store_true", help="print the result document as JSON")

    def handle(self, *args, **options):
        try:
            calibrator = core.read_calibrator(options["calibrator"])
            tables = [core.read_rtable(path, calibrator) for path in options["rtables"]]
            result = core.reduce_plate(
                calibrator, tables,
                orientation_deg=options["orientation"],
                fit_min_deg=options["fit_min_deg"],
                cfl_criterion=options["cfl"],
            )
        except core.ReductionInputError as error:
            self.stderr.write(str(error))
            sys.exit(EXIT_BAD_INPUT)
        if options["json"]:
            self.stdout.write(json.dumps(result.to_dict(), indent=2))
        else:
            self.stdout.write(format_result(result))


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return value


def format_result(result: core.PlateResult) -> str:
    """The Table 5 and Table 8 layouts of each diameter, then the plate summary."""
    parts = [_diameter_text(result, diameter) for diameter in result.diameters]
    parts.append(_summary_text(result))
    return "\n\n".join(parts) + "\n"


def _diameter_text(result, diameter) -> str:
    document = diameter.to_dict()
    lines = [
        f"Diameter {diameter.name}  ({diameter.source})",
        "",
        "Table 5. Tipping from the distortion of opposite images (* = fit angle)",
        *("  " + line for line in table5_lines(document)),
        f"  mean of the fit angles: f tan epsilon = {diameter.f_tan_epsilon_mm:.4f} mm "
        f"(positive toward bank {diameter.banks[1]}), epsilon = {diameter.epsilon_deg:.4f} deg "
        f"({diameter.epsilon_deg * 60:.1f}')",
        "",
        f"Table 8. Distortion compensated for tipping (mm); dF = EFL - CFL = {diameter.delta_f_mm:.4f} mm",
        *("  " + line for line in table8_lines(document)),
    ]
    return "\n".join(lines)


def _summary_text(result) -> str:
    x, y = result.center_image_mm
    px, py = result.point_of_symmetry_mm
    lines = [
        f"Plate summary  (orientation {result.orientation_deg:g} deg, fit angles >= {result.fit_min_deg:g} deg, "
        f"CFL criterion {result.cfl_criterion})",
        _row(["diameter", "EFL", "EFL corr.", "f tan eps", "epsilon", "CFL"]),
        _row(["", "mm", "mm (eq 8)", "mm", "deg", "mm"]),
    ]
    for d in result.diameters:
        lines.append(_row([d.name, d.efl_mm, d.efl_corrected_mm, d.f_tan_epsilon_mm, d.epsilon_deg, d.cfl_mm]))
    lines += [
        "",
        f"  EFL (mean of diameters)        {result.efl_mm:10.4f} mm",
        f"  CFL                            {result.cfl_mm:10.4f} mm   (dF = {result.delta_f_mm:.4f} mm)",
        f"  resultant f tan epsilon        {result.f_tan_epsilon_mm:10.4f} mm",
        f"  epsilon                        {result.epsilon_deg:10.4f} deg  ({result.epsilon_deg * 60:.2f} minutes)",
        f"  central image d (x, y)         ({x:.4f}, {y:.4f}) mm, azimuth {result.azimuth_deg:.2f} deg",
        f"  point of symmetry (x, y)       ({px:.4f}, {py:.4f}) mm from the central image",
        "",
        "  Distortion referred to the CFL (mean of the four semi-diagonals)",
        "  " + "  ".join(f"{b:>7g}" for b in result.beta_nominal_deg) + "   deg",
        "  " + "  ".join(cell(mm, 4).rjust(7) for mm in result.distortion_mm) + "   mm",
    ]
    return "\n".join(lines)


def _row(cells) -> str:
    return "  " + row(cells, width=12)
