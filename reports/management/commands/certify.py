"""``manage.py certify``: the calibration adjustment of all plates, without the database.

    python manage.py certify --calibrator calibrator.csv \\
        --plate 0 I-II.csv III-IV.csv [1A-fiducials.csv] --plate 180 2B-I-II.csv 2B-III-IV.csv [--json]

A plate's file whose header is ``point,x_mm,y_mm`` is its fiducial file (at most one per plate).

Bad input prints one line ``FILE:LINE: reason`` on stderr and exits with 2.
"""

import json
import sys

from django.core.management.base import BaseCommand

from calibration import reduction as core
from calibration.management.commands.reduce import EXIT_BAD_INPUT, _finite
from calibration.reduction.adjustment.stated import INPUTS
from reports.certified_text import certified_lines

# A value's name in the help, by its unit (ASCII, as a shell user types it).
METAVARS = {"mm": "MM", "°": "DEG", "ppm": "PPM", "°C": "DEGC", "ppm/K": "PPM/K"}


class Command(BaseCommand):
    help = "Certify a calibration: one least-squares adjustment of every plate (METHOD.md part 2)."
    requires_system_checks = []

    def create_parser(self, prog_name, subcommand, **kwargs):
        """On the command line, a bad option is one line on stderr and status 2, as every bad input."""
        parser = super().create_parser(prog_name, subcommand, **kwargs)
        if parser.called_from_command_line:
            def error(message):
                sys.stderr.write(f"certify: {message}\n")
                sys.exit(EXIT_BAD_INPUT)

            parser.error = error
        return parser

    def add_arguments(self, parser):
        parser.add_argument("--calibrator", required=True, metavar="FILE", help="the calibrator file (CSV or XLSX)")
        parser.add_argument("--plate", nargs="+", action="append", required=True, metavar="ORIENTATION FILE",
                            help="a plate: its orientation in degrees, then one r-table per diameter and optionally "
                                 "its fiducial file (point,x_mm,y_mm); repeat per plate")
        parser.add_argument("--cfl", choices=core.CFL_CRITERIA, default=core.DEFAULT_CFL_CRITERION,
                            help="criterion for the calibrated focal length (default balanced)")
        parser.add_argument("--fit-min-deg", type=_finite, default=core.DEFAULT_FIT_MIN_DEG, metavar="DEG",
                            help="fit angles of Part 1, which gives the starting values (default 20)")
        for spec in INPUTS:  # each stated input, as the core declares it (its default, unit and meaning)
            parser.add_argument(spec.flag, type=_finite, default=spec.default, metavar=METAVARS[spec.unit],
                                help=f"{spec.meaning[:1].lower()}{spec.meaning[1:]} (default {spec.default:g})")
        parser.add_argument("--temperature-c", type=_finite, default=20.0, metavar="DEGC",
                            help="temperature of the plates on the comparator; r is corrected to 20 (default 20)")
        parser.add_argument("--asymmetry", choices=core.ASYMMETRY_CHOICES, default="test",
                            help="the 2-theta term: used when the F test at 1 %% asks for it (test, the default), "
                                 "always or never")
        parser.add_argument("--json", action="store_true", help="print the certified document as JSON")

    def handle(self, *args, **options):
        try:
            calibrator = core.read_calibrator(options["calibrator"])
            plates, fiducials = [], []
            for plate in options["plate"]:
                orientation = _orientation(plate[0])
                read = [core.read_plate_file(path, calibrator) for path in plate[1:]]
                found = [item for item in read if isinstance(item, core.FiducialFile)]
                if len(found) > 1:
                    raise core.FiducialError(found[1].source, None, "a second fiducial file for one plate "
                                                                    f"(the first is {found[0].source})")
                fiducials.append(found[0] if found else None)
                plates.append((orientation, [item for item in read if not isinstance(item, core.FiducialFile)]))
            adjustment = core.adjust_calibration(
                calibrator, plates, cfl_criterion=options["cfl"], fit_min_deg=options["fit_min_deg"],
                temperature_c=options["temperature_c"], asymmetry=options["asymmetry"], fiducials=fiducials,
                **{spec.name: options[spec.name] for spec in INPUTS},
            )
        except core.ReductionInputError as error:
            self.stderr.write(str(error))
            sys.exit(EXIT_BAD_INPUT)
        except ValueError as error:
            self.stderr.write(f"certify: {error}")
            sys.exit(EXIT_BAD_INPUT)
        document = adjustment.to_dict()
        if options["json"]:
            self.stdout.write(json.dumps(document, indent=2))
        else:
            self.stdout.write("\n".join(certified_lines(document)) + "\n")


def _orientation(text: str) -> float:
    try:
        return _finite(text)
    except Exception:
        raise ValueError(f"--plate takes the orientation in degrees first, then its r-tables; got {text!r}") from None
