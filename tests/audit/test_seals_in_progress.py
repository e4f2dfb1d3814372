"""A seal of a record still being worked on (apart from tests/audit/test_seals_everywhere.py, whose tests share
one issued certificate)."""

from django.db.models import F

from tests.audit.test_insider import run_verify


def test_a_measured_r_edited_with_sql_stays_found_after_its_r_table_is_superseded(calibration, people):
    """An outside tester's case: a measured r edited with SQL, then a new upload superseded its r-table (the
    application saves it again): the seal of that save took the edited measurements as they were."""
    from calibration import services as lab
    from calibration.models import Measurement, RTable
    from tests.factories import seed_files

    rtable = RTable.objects.filter(plate__calibration=calibration, superseded_at__isnull=True).order_by("pk").first()
    Measurement.objects.filter(pk=rtable.measurements.order_by("pk").first().pk).update(r_mm=F("r_mm") + 0.01)
    assert run_verify()[0] == 1
    files = [lab.UploadedFile(f.name, f.content + b"\n") for f in seed_files()]
    lab.rtables_upload(plate=rtable.plate, files=files, user=people["tech"])
    rtable.refresh_from_db()
    assert rtable.superseded_at is not None
    status, out = run_verify()
    assert status == 1 and f"calibration.rtable {rtable.pk}: its row differed from its seal" in out
    assert "in measurements_sha256" in out


def test_a_draft_set_to_accepted_with_sql_is_named(calibration):
    """An outside tester's case: the shared world of tests/audit/test_seals_everywhere.py holds only an issued
    calibration, so a calibration still in progress set to accepted with SQL (to skip review) was checked
    nowhere; here it is, and verify_audit names it."""
    from calibration.models import Calibration

    assert calibration.status == Calibration.Status.IN_PROGRESS and not calibration.certificates.exists()
    Calibration.objects.filter(pk=calibration.pk).update(status="accepted")
    status, out = run_verify()
    assert status == 1 and f"calibration {calibration.pk}: differs from its seal" in out and "in status" in out
