"""``manage.py backup [--output FILE]``: a consistent backup of the lab (records, files, PDFs).

Into the backup storage (``BACKUP_DIR``, or the bucket's ``backups/`` with ``STORAGE=s3``), or into the local
file ``--output`` names."""

from pathlib import Path

from django.core.management.base import BaseCommand, CommandError
from django.utils import timezone

from audit.backup import BackupError, backup_to_storage, create_backup
from common import storage


class Command(BaseCommand):
    help = "Write a consistent backup of the whole laboratory to a .tar.gz archive in the backup storage."

    def add_arguments(self, parser):
        parser.add_argument("--output", type=Path, help="a local file instead of the backup storage")

    def handle(self, *args, output, **options):
        try:
            if output is not None:
                manifest = create_backup(output)
                written = str(output)
            else:
                from django.core.files.storage import storages

                name, manifest = backup_to_storage(f"lab-{timezone.now():%Y%m%d-%H%M%S}.tar.gz")
                written = f"{storage.where(storages['backups'])} as {name}"
        except BackupError as error:
            raise CommandError(str(error)) from None
        except storage.StorageUnavailable as error:
            raise CommandError(f"no backup written: {error}") from None
        self.stdout.write(f"Backup written to {written} ({manifest['bytes']} bytes, sha256 {manifest['sha256']})")
