"""Uploaded files and issued PDFs in the file storage: stored as received, once, and checked on every read."""

import hashlib
from io import StringIO
from pathlib import Path

import pytest
from django.conf import settings
from django.core.management import call_command
from django.urls import reverse

from audit.models import AuditEvent
from calibration.models import RTable
from common import storage
from equipment.models import CalibratorConfiguration
from tests.factories import new_calibration


def on_disk(name: str) -> bytes:
    return (Path(settings.MEDIA_ROOT) / name).read_bytes()


def test_files_are_stored_as_received_once_under_their_sha256(lab_setup, seed_dir, people):
    new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A", "3A"))  # both plates read from 1A's files
    rtables = list(RTable.objects.all())
    assert len(rtables) == 4  # the same two files for both plates: four records ...
    assert len({r.stored_as for r in rtables}) == 2  # ... and two stored files
    for rtable in rtables:
        received = (seed_dir / rtable.file_name).read_bytes()
        assert on_disk(rtable.stored_as) == received == rtable.content
        assert rtable.stored_as == f"rtables/{rtable.sha256[:2]}/{hashlib.sha256(received).hexdigest()}.csv"
    configuration = CalibratorConfiguration.objects.get()
    assert on_disk(configuration.stored_as) == (seed_dir / "calibrator.csv").read_bytes()


def test_a_changed_stored_pdf_is_never_served_and_verify_storage_names_it(issued, people, client):
    path = Path(settings.MEDIA_ROOT) / issued.stored_as
    path.write_bytes(path.read_bytes() + b"%% appended")
    downloads = AuditEvent.objects.filter(kind=AuditEvent.Kind.DOWNLOAD).count()
    client.force_login(people["signatory"])
    response = client.get(reverse("reports:pdf", args=[issued.number]))
    assert response.status_code == 503
    assert b"failed its integrity check" in response.content
    assert response["Content-Type"].startswith("text/html")
    assert AuditEvent.objects.filter(kind=AuditEvent.Kind.DOWNLOAD).count() == downloads  # no download recorded

    err = StringIO()
    with pytest.raises(SystemExit) as exit_:
        call_command("verify_storage", stdout=StringIO(), stderr=err)
    assert exit_.value.code == 1
    assert err.getvalue().strip() == f"stored file {issued.stored_as} does not match its SHA-256 {issued.sha256}"


def test_verify_storage_passes_and_lists_unreferenced_files(issued):
    storage.store("rtables", b"left by a transaction that rolled back", ".csv")
    out = StringIO()
    call_command("verify_storage", stdout=out)
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("unreferenced: rtables/")
    # the calibrator file and its own certificate, two r-tables, the certificate PDF and its DCC
    assert lines[-1] == "The file storage is intact: 6 files, 1 unreferenced."


def test_verify_storage_checks_equipment_and_calibrator_certificates(issued):
    from equipment.models import CalibratorConfiguration
    from tests.factories import a_comparator

    record = a_comparator().certificates.get()
    assert call_verify() == 0
    configuration = CalibratorConfiguration.objects.get()
    for name in (record.stored_as, configuration.certificate_stored_as):
        path = Path(settings.MEDIA_ROOT) / name
        kept = path.read_bytes()
        path.write_bytes(kept + b" changed")
        assert call_verify() == 1, name
        path.write_bytes(kept)


def call_verify() -> int:
    try:
        call_command("verify_storage", stdout=StringIO(), stderr=StringIO())
    except SystemExit as stopped:
        return stopped.code
    return 0


def test_a_half_written_file_is_written_again():
    content = b"beta,r_I,r_II\n7.5,20.0,20.0\n"
    name, digest = storage.store("rtables", content, ".csv")
    (Path(settings.MEDIA_ROOT) / name).write_bytes(content[:9])  # a writer died halfway
    assert storage.store("rtables", content, ".csv") == (name, digest)
    assert on_disk(name) == content
    with pytest.raises(storage.StoredFileDamaged, match="do not match"):
        storage.put(name, b"other bytes", digest)
