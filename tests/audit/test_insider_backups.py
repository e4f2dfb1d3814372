"""An insider with the database (but not the audit key) against the backups: a backup is an anchor of the
audit chain, and a manifest edited or signed with another key is refused (issue 12, item 5). Apart from
tests/audit/test_insider.py because a backup commits (these tests are transactional)."""

from io import StringIO

import pytest
from django.core.management import call_command

from audit import backup
from audit import log as audit
from audit.models import AuditChain, AuditEvent
from tests.audit.archives import with_manifest_edited
from tests.audit.test_insider import run_verify, truncate_from

pytestmark = pytest.mark.usefixtures("table_owner")  # tests/audit/conftest.py


@pytest.mark.django_db(transaction=True)
def test_the_newest_backup_in_the_backup_folder_is_an_anchor_too(issued, tmp_path, settings):
    settings.BACKUP_DIR = tmp_path / "backups"
    call_command("backup", stdout=StringIO())
    head = audit.head()[0]
    # the PDFs are gone too: only the backup, outside the database, remembers the head
    from django.core.files.storage import storages

    from common import storage

    for name in storage.all_names("certificates"):
        storages["default"].delete(name)
    truncate_from(head)
    status, out = run_verify()
    assert status == 1 and f"event {head} (the backup lab-" in out


@pytest.mark.django_db(transaction=True)
def test_a_truncated_log_is_caught_by_a_backups_anchor(issued, tmp_path):
    archive = tmp_path / "lab.tar.gz"
    manifest = backup.create_backup(archive)
    assert manifest["audit_head"] == audit.anchor_text()
    AuditEvent.objects.all().delete()
    AuditChain.objects.filter(pk=1).update(last_id=0, last_hash=audit.GENESIS)
    status, out = run_verify("--anchor", str(archive))
    assert status == 1 and "is recorded outside the database but no longer in the chain" in out


@pytest.mark.django_db(transaction=True)
def test_a_manifest_edited_and_re_hashed_is_refused_by_restore(issued, tmp_path):
    archive = tmp_path / "lab.tar.gz"
    backup.create_backup(archive)
    # the sha256s stay consistent
    edited = with_manifest_edited(archive, tmp_path / "edited.tar.gz",
                                  lambda manifest: manifest.update(created_at="2020-01-01T00:00:00+00:00"))
    with pytest.raises(backup.BackupError, match="does not match its signature"):
        backup.restore_backup(edited)


@pytest.mark.django_db(transaction=True)
def test_a_manifest_signed_with_another_key_is_refused(issued, tmp_path, settings):
    archive = tmp_path / "lab.tar.gz"
    backup.create_backup(archive)
    settings.AUDIT_KEYS = "other:" + "z" * 40
    with pytest.raises(backup.BackupError, match="not signed with a key of this laboratory"):
        backup.restore_backup(archive)
