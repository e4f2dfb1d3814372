"""``manage.py verify_audit``: walk the audit log's hash chain; exit 1 at the first broken link."""

import sys

from django.core.management.base import BaseCommand

from calibration.audit import verify
from calibration.models import AuditEvent


class Command(BaseCommand):
    help = "Check that no audit event was changed or deleted."

    def handle(self, *args, **options):
        problems = verify()
        if problems:
            for problem in problems:
                self.stderr.write(problem)
            sys.exit(1)
        self.stdout.write(f"The audit log is intact: {AuditEvent.objects.count()} events.")
