"""``manage.py backup [--output FILE]``: a consistent backup of the lab (records, files, PDFs)."""

from pathlib import Path

from django.conf import settings
from django.core.management.base import BaseCommand, CommandError
from django.utils import timezone

from audit.backup import BackupError, create_backup


class Command(BaseCommand):
    help = "Write a consistent backup of the whole laboratory to a .tar.gz archive."

    def add_arguments(self, parser):
        parser.add_argument("--output", type=Path)

    def handle(self, *args, output, **options):
        output = output or Path(settings.BACKUP_DIR) / f"lab-{timezone.now():%Y%m%d-%H%M%S}.tar.gz"
        try:
            manifest = create_backup(output)
        except BackupError as error:
            raise CommandError(str(error)) from None
        self.stdout.write(f"Backup written to {output} ({manifest['bytes']} bytes, sha256 {manifest['sha256']})")
