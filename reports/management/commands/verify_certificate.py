"""``manage.py verify_certificate FILE``: is this PDF or DCC one the laboratory signed and issued? Offline.

Checks the file's signature (PAdES for a PDF, the XML signature of a DCC) against the laboratory's trust
roots, and looks its bytes up among the issued revisions. Exit status 0 when the signature is intact and
trusted and the bytes are an issued revision (a superseded one says so), 1 otherwise (also when the file
could not be checked within the limits of common/confined.py).

``--at 2032-06-01`` checks as on that day (UTC): how the file will read then. A timestamped signature
(PAdES-B-T) is judged at its timestamp's time whatever the day; one without is judged on the day given.
"""

import datetime
import sys
from pathlib import Path

from django.core.management.base import BaseCommand, CommandError

from reports.selectors import examination_verdict
from reports.signing import examine


class Command(BaseCommand):
    help = "Check the signature of a certificate's PDF or DCC file and whether it is a revision issued here."

    def add_arguments(self, parser):
        parser.add_argument("file", type=Path)
        parser.add_argument("--at", default="", help="check as at this date or time (ISO 8601, UTC unless it "
                                                     "says otherwise), e.g. 2032-06-01")

    def handle(self, *args, file, at, **options):
        try:
            moment = datetime.datetime.fromisoformat(at) if at else None
        except ValueError:
            raise CommandError(f"--at {at!r}: not a date or time such as 2032-06-01 or 2032-06-01T12:00") from None
        if moment is not None and moment.tzinfo is None:
            moment = moment.replace(tzinfo=datetime.UTC)
        if moment is not None and not 1900 <= moment.year <= 9000:
            raise CommandError(f"--at {at!r}: a day between the years 1900 and 9000")
        try:
            data = file.read_bytes()
        except OSError as error:
            raise CommandError(f"{file}: {error.strerror or error}") from None
        verdict = examination_verdict(examine(data, at=moment))
        for line in verdict.lines:
            self.stdout.write(line)
        if verdict.genuine:
            superseded = not verdict.certificate.is_current
            self.stdout.write(("GENUINE, SUPERSEDED: " if superseded else "GENUINE: ") + verdict.summary)
        elif verdict.examination.unchecked:
            self.stdout.write("COULD NOT BE CHECKED: " + verdict.summary)
        else:
            self.stdout.write("NOT GENUINE: " + verdict.summary)
        if not verdict.genuine:
            sys.exit(1)
