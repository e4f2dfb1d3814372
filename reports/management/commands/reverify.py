"""``manage.py reverify [--all | NUMBER...]``: re-reduce issued calibrations and compare every certified figure.

Exit status 1 when any figure differs by more than 0.0005 mm or 0.0001 degree.
"""

import sys

from django.core.management.base import BaseCommand, CommandError

from reports.models import Certificate
from reports.reverify import reverify_certificate


class Command(BaseCommand):
    help = "Re-reduce issued calibrations from their stored r-tables and compare every certified figure."

    def add_arguments(self, parser):
        parser.add_argument("numbers", nargs="*", metavar="NUMBER")
        parser.add_argument("--all", action="store_true", help="every issued revision")

    def handle(self, *args, numbers, all, **options):
        if all == bool(numbers):
            raise CommandError("give --all or one or more certificate numbers")
        certificates = Certificate.objects.order_by("number", "revision")
        if numbers:
            certificates = certificates.filter(number__in=numbers)
            missing = set(numbers) - set(certificates.values_list("number", flat=True))
            if missing:
                raise CommandError(f"no certificate {', '.join(sorted(missing))}")
        checked, differences = 0, []
        for certificate in certificates.iterator():
            found = reverify_certificate(certificate)
            differences += found
            checked += 1
            if not found:
                self.stdout.write(f"{certificate}: every certified figure reproduced")
        for difference in differences:
            self.stdout.write(str(difference))
        self.stdout.write(f"{checked} certificate revision(s) checked, {len(differences)} difference(s)")
        if differences:
            sys.exit(1)
