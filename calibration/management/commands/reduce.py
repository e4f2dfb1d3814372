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
        parser.add_argument("--fit-min-deg", type=_finite, default=20.0, metavar="DEG",
                            help="nominal angles at or above this are fit angles (default 20)")
        parser.add_argument("--cfl", choices=core.CFL_CRITERIA, default="balanced",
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
    first, second = diameter.banks
    lines = [
        f"Diameter {diameter.name}  ({diameter.source})",
        "",
        "Table 5. Tipping from the distortion of opposite images (* = fit angle)",
        _row(["beta", f"D {first}", f"D {second}", "(D2-D1)/2", "f tan eps"]),
        _row(["deg", "mm", "mm", "mm", "mm"]),
    ]
    for row in diameter.table5():
        mark = "*" if row["used"] else " "
        lines.append(_row([
            f"{row['beta_deg']:g}{mark}", row["d_first_mm"], row["d_second_mm"],
            row["half_difference_mm"], row["f_tan_epsilon_mm"],
        ]))
    lines += [
        f"  mean of the fit angles: f tan epsilon = {diameter.f_tan_epsilon_mm:.4f} mm "
        f"(positive toward bank {second}), epsilon = {diameter.epsilon_deg:.4f} deg "
        f"({diameter.epsilon_deg * 60:.1f}')",
        "",
        f"Table 8. Distortion compensated for tipping (mm); dF = EFL - CFL = {diameter.delta_f_mm:.4f} mm",
        _row(["bank", "beta", "(1) D", "(2) tip", "(3) comp", "(4) mean", "(5) dep", "(6) dF t", "(7) CFL"]),
        _row(["", "deg", "measured", "", "(1)+(2)", "of (3)", "(3)-(4)", "", "(4)+(6)"]),
    ]
    for row in diameter.table8():
        lines.append(_row([
            row["bank"], f"{row['beta_deg']:g}", row["measured_mm"], row["tipping_mm"], row["compensated_mm"],
            row["averaged_mm"], row["departure_mm"], row["cfl_shift_mm"], row["cfl_distortion_mm"],
        ]))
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
        "  " + "  ".join(_cell(mm).rjust(7) for mm in result.distortion_mm) + "   mm",
    ]
    return "\n".join(lines)


def _row(cells) -> str:
    return "  " + "".join(_cell(cell).rjust(12) for cell in cells)


def _cell(value) -> str:
    if isinstance(value, str):
        return value
    # -0.00001 is shown as 0.0000, not -0.0000
    return f"{value:.4f}" if round(value, 4) != 0 else f"{0.0:.4f}"
