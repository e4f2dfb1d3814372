"""A backup of a populated laboratory restores every row and every stored file byte for byte."""

import hashlib
import shutil
from io import StringIO

import pytest
from django.conf import settings
from django.core.management import call_command
from django.db import connection

from audit.backup import check_stored_files, stored_files
from audit.log import verify
from audit.models import AuditEvent
from calibration.models import Customer, RTable
from common.storage import StoredFileDamaged
from reports import services
from reports.models import Certificate
from tests.factories import PASSWORD


def every_row() -> dict:
    tables = {}
    with connection.cursor() as cursor:
        for table in sorted(connection.introspection.table_names()):
            cursor.execute(f'SELECT * FROM "{table}" ORDER BY 1')
            tables[table] = [tuple(bytes(v) if isinstance(v, memoryview) else v for v in row)
                             for row in cursor.fetchall()]
    return tables


@pytest.mark.django_db(transaction=True)
def test_backup_and_restore_round_trip(issued, people, tmp_path, table_owner):
    services.certificate_amend(certificate=issued, user=people["signatory"], password=PASSWORD, reason="typo")
    before = every_row()
    pdf_hashes = {c.pk: hashlib.sha256(bytes(c.pdf)).hexdigest() for c in Certificate.objects.all()}
    archive = tmp_path / "lab.tar.gz"
    out = StringIO()
    call_command("backup", "--output", str(archive), stdout=out)
    assert "Backup written to" in out.getvalue()

    # the lab goes on, and then something is lost: records and the whole file storage
    Customer.objects.create(name="Added after the backup")
    AuditEvent.objects.all().delete()
    assert every_row() != before
    shutil.rmtree(settings.MEDIA_ROOT)
    with pytest.raises(StoredFileDamaged, match="missing"):
        _ = Certificate.objects.first().pdf

    # the customer added after it was sealed (an audit event): the backup is older than the lab, said so
    call_command("restore", str(archive), "--older", stdout=StringIO())
    after = every_row()
    assert after == before
    for certificate in Certificate.objects.all():
        assert hashlib.sha256(bytes(certificate.pdf)).hexdigest() == pdf_hashes[certificate.pk] == certificate.sha256
    for rtable in RTable.objects.all():
        assert hashlib.sha256(bytes(rtable.content)).hexdigest() == rtable.sha256
    assert verify() == []
    assert check_stored_files(stored_files()) == ([], [])


@pytest.mark.django_db
def test_restore_refuses_a_damaged_archive(tmp_path):
    from django.core.management.base import CommandError

    bad = tmp_path / "bad.tar.gz"
    bad.write_bytes(b"not an archive")
    with pytest.raises(CommandError, match="bad.tar.gz"):
        call_command("restore", str(bad))
    with pytest.raises(CommandError, match="no such file"):
        call_command("restore", str(tmp_path / "missing.tar.gz"))


@pytest.mark.django_db(transaction=True)
def test_restore_refuses_an_archive_whose_stored_file_was_changed(issued, tmp_path):
    import io
    import json
    import tarfile

    archive = tmp_path / "lab.tar.gz"
    call_command("backup", "--output", str(archive), stdout=StringIO())
    damaged = tmp_path / "damaged.tar.gz"
    with tarfile.open(archive) as source, tarfile.open(damaged, "w:gz") as target:
        manifest = json.loads(source.extractfile("manifest.json").read())
        for member in source.getmembers():
            content = source.extractfile(member).read()
            if member.name == f"files/{issued.stored_as}":
                content = content[:-1] + bytes([content[-1] ^ 1])
            member.size = len(content)
            target.addfile(member, io.BytesIO(content))
    assert issued.stored_as in manifest["files"]
    before = every_row()
    from django.core.management.base import CommandError

    with pytest.raises(CommandError, match=f"file {issued.stored_as} does not match"):
        call_command("restore", str(damaged))
    assert every_row() == before



@pytest.mark.django_db(transaction=True)
def test_an_older_backup_does_not_restore_over_a_newer_lab_unless_asked(issued, people, tmp_path):
    from django.core.management.base import CommandError

    archive = tmp_path / "lab.tar.gz"
    call_command("backup", "--output", str(archive), stdout=StringIO())
    newer = services.certificate_amend(certificate=issued, user=people["signatory"], password=PASSWORD,
                                       reason="the address")
    with pytest.raises(CommandError, match="older than the lab, and restoring it would lose what came after"):
        call_command("restore", str(archive), stdout=StringIO())
    assert Certificate.objects.filter(pk=newer.pk).exists()  # nothing was restored
    call_command("restore", str(archive), "--older", stdout=StringIO())
    assert not Certificate.objects.filter(pk=newer.pk).exists()
    assert verify() == []


@pytest.mark.django_db(transaction=True)
def test_the_backups_anchor_is_read_before_its_copy(issued, tmp_path, monkeypatch):
    """An event written while the copy is made must not be named by the anchor: the anchor is the head
    before the copy, so the restored chain always holds it."""
    from audit import backup
    from audit import log as audit
    from common import events
    from common.events import EventKind

    copy = backup.sqlite3.connect if connection.vendor == "sqlite" else None
    head_before = audit.head()
    real_run = backup.subprocess.run

    def copying_while_the_lab_works(*args, **kwargs):
        events.record(EventKind.RECORD, data={"action": "written during the copy"})
        return real_run(*args, **kwargs)

    if copy is not None:
        real_connect = backup.sqlite3.connect

        def connect(*args, **kwargs):
            events.record(EventKind.RECORD, data={"action": "written during the copy"})
            return real_connect(*args, **kwargs)

        monkeypatch.setattr(backup.sqlite3, "connect", connect)
    else:
        monkeypatch.setattr(backup.subprocess, "run", copying_while_the_lab_works)
    manifest = backup.create_backup(tmp_path / "lab.tar.gz")
    assert manifest["audit_head"] == f"audit-head {head_before[0]} {head_before[1]}"
    assert audit.head()[0] == head_before[0] + 1
