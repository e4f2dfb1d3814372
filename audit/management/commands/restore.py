"""``manage.py restore ARCHIVE``: replace the database's contents with a backup's.

ARCHIVE is a local file, or else the name of a backup in the backup storage (``lab-YYYYMMDD-HHMMSS.tar.gz``,
as ``manage.py backup`` printed it); ``--list`` names those, the newest first."""

import tarfile
from pathlib import Path

from django.core.files.storage import storages
from django.core.management.base import BaseCommand, CommandError

from audit.backup import BackupError, restore_backup, restore_stored_backup, stored_backups
from common import storage


class Command(BaseCommand):
    help = ("Restore a backup made by manage.py backup (the database's present contents are replaced): a local "
            "file, or a backup's name in the backup storage.")

    def add_arguments(self, parser):
        parser.add_argument("archive", nargs="?")
        parser.add_argument("--older", action="store_true",
                            help="restore a backup older than the lab as it is (what came after is lost)")
        parser.add_argument("--list", action="store_true", dest="list_backups",
                            help="list the backup storage's backups, newest first")

    def handle(self, *args, archive=None, older=False, list_backups=False, **options):
        where = storage.where(storages["backups"])
        try:
            if list_backups:
                for name in stored_backups():
                    self.stdout.write(name)
                return
            if not archive:
                raise CommandError("name the backup to restore: a local file, or a name that restore --list gives")
            local = Path(archive)
            if local.is_file():
                manifest = restore_backup(local, older=older)
            elif "/" in archive or archive not in stored_backups():
                raise CommandError(f"{archive}: no such file, nor a backup of that name in {where}")
            else:
                manifest = restore_stored_backup(archive, older=older)
        except storage.StorageUnavailable as error:
            raise CommandError(f"{archive or where}: {error}") from None
        except BackupError as error:
            raise CommandError(f"{archive}: {error}") from None
        except (KeyError, OSError, ValueError, tarfile.TarError) as error:
            raise CommandError(f"{archive}: not a backup of this laboratory ({error})") from None
        self.stdout.write(f"Restored the backup of {manifest['created_at']} from {archive}")
