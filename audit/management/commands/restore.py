"""``manage.py restore FILE``: replace the database's contents with a backup's."""

import tarfile
from pathlib import Path

from django.core.management.base import BaseCommand, CommandError

from audit.backup import BackupError, restore_backup


class Command(BaseCommand):
    help = "Restore a backup made by manage.py backup (the database's present contents are replaced)."

    def add_arguments(self, parser):
        parser.add_argument("archive", type=Path)
        parser.add_argument("--older", action="store_true",
                            help="restore a backup older than the lab as it is (what came after is lost)")

    def handle(self, *args, archive, older=False, **options):
        if not archive.is_file():
            raise CommandError(f"{archive}: no such file")
        try:
            manifest = restore_backup(archive, older=older)
        except BackupError as error:
            raise CommandError(f"{archive}: {error}") from None
        except (KeyError, OSError, ValueError, tarfile.TarError) as error:
            raise CommandError(f"{archive}: not a backup of this laboratory ({error})") from None
        self.stdout.write(f"Restored the backup of {manifest['created_at']} from {archive}")
