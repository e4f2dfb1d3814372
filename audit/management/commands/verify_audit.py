"""``manage.py verify_audit [--anchor FILE ...]``: walk the audit log's keyed hash chain; exit 1 at a broken link.

An anchor is a file that holds ``audit-head ID HASH`` lines, written outside the
database: a backup archive's manifest, an issued certificate's PDF (its
metadata), or ``manage.py verify_audit --print-anchor`` kept elsewhere (cron).
Each anchor's event must still be in the chain with that hash. Besides those
given, it finds the newest itself, outside the database: the newest issued PDFs
in the file storage (by the time they were written) and the newest backups in
the backup storage (``BACKUP_DIR``, or the bucket's ``backups/``), so that
deleting the newest events (or all of them) is caught without being told
where to look.
"""

import sys
import tarfile
from pathlib import Path

from django.core.files.storage import storages
from django.core.management.base import BaseCommand, CommandError

from audit import seals
from audit.backup import open_stored_backup, stored_backups
from audit.log import anchor_text, anchors_in, verify
from audit.models import AuditEvent
from common import storage


class Command(BaseCommand):
    help = ("Check that no audit event was changed, deleted or re-chained, and that every sealed record (issued "
            "certificates, stored files' hashes, accounts' credentials and roles, authorisations) agrees with "
            "its newest seal.")

    def add_arguments(self, parser):
        parser.add_argument("--anchor", action="append", default=[], metavar="FILE",
                            help="a backup archive, an issued PDF or a text file with 'audit-head ID HASH' lines")
        parser.add_argument("--print-anchor", action="store_true", help="print the head of the chain and stop")

    def handle(self, *args, **options):
        if options["print_anchor"]:
            self.stdout.write(anchor_text())
            return
        anchors = []
        for name in options["anchor"]:
            found = anchors_in(_anchor_bytes(Path(name)))
            if not found:
                self.stderr.write(f"{name}: holds no 'audit-head ID HASH' anchor")
                sys.exit(2)
            anchors += found
        try:
            found_here = newest_anchors()
        except storage.StorageUnavailable as error:  # the anchors outside the database cannot be looked for
            raise CommandError(f"the newest anchors cannot be read: {error}") from None
        if found_here:
            event_id, _, source = max(found_here)
            self.stdout.write(f"Newest anchor found outside the database: event {event_id} ({source}).")
        anchors += [(event_id, digest) for event_id, digest, _ in found_here]
        problems = verify(anchors) + seals.check()
        if problems:
            for problem in problems:
                self.stderr.write(problem)
            sys.exit(1)
        self.stdout.write(f"The audit log is intact: {AuditEvent.objects.count()} events"
                          + (f", {len(anchors)} anchor(s) held." if anchors else "."))


def _anchor_bytes(path: Path) -> bytes:
    if tarfile.is_tarfile(path):
        with tarfile.open(path) as archive:
            return archive.extractfile("manifest.json").read()
    return path.read_bytes()


def _manifest_of_stored(name: str) -> bytes:
    with open_stored_backup(name) as copy, tarfile.open(fileobj=copy, mode="r:gz") as archive:
        return archive.extractfile("manifest.json").read()


NEWEST = 20  # how many of the newest PDFs and backups are read for their anchors


def newest_anchors() -> list[tuple[int, str, str]]:
    """(event id, hash, where) of the anchors in the newest issued PDFs of the file storage and the newest
    backups of the backup storage: files the database does not hold, so that a cut chain cannot hide them.
    A storage that cannot be listed raises ``StorageUnavailable``: no anchor is taken as absent for that; one
    file it lists but refuses to give is passed over (an object's own policy, a backup still being written)."""
    found = []
    for name in _newest_stored("certificates"):
        try:
            found += [(event_id, digest, f"the issued PDF {name}") for event_id, digest in anchors_in(_read(name))]
        except OSError:  # refused for this object alone, or gone since it was listed
            continue
    for name in stored_backups()[:NEWEST]:
        try:
            found += [(event_id, digest, f"the backup {name}") for event_id, digest in
                      anchors_in(_manifest_of_stored(name))]
        except (OSError, storage.StorageUnavailable, KeyError, EOFError, tarfile.TarError):  # EOFError: being written
            continue
    return found


def _newest_stored(folder: str) -> list[str]:
    return storage.newest(storage.all_names(folder), NEWEST)


def _read(name: str) -> bytes:
    try:
        with storages["default"].open(name, "rb") as handle:
            return handle.read()
    except Exception as error:
        if storage.describe(error) is None or isinstance(error, OSError):
            raise
        raise OSError(f"{name}: {storage.describe(error)}") from error  # refused for this object alone
