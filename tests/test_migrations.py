"""The migration chain stands alone: it runs forward from an empty database and from the
previous release's schema with its data (django-test-migrations), and the models agree with it."""

import hashlib
from io import StringIO
from pathlib import Path

import pytest
from django.core.management import call_command
from django.utils import timezone

from audit import log
from audit.models import AuditEvent
from calibration.models import Customer
from equipment.models import CalibratorConfiguration

# The newest migrations of the previous release (before the audit app).
PREVIOUS_RELEASE = [("calibration", "0013_keyed_audit"), ("reports", "0007_verification_key")]
# The newest of each app, which the current models describe.
LATEST = [("calibration", "0036_customer_address_parts"), ("reports", "0014_certificate_dcc_uuid"),
          ("audit", "0013_seal_dcc_uuid_and_address_parts"), ("equipment", "0002_stated_inputs_bounded"),
          ("accounts", "0001_initial")]


@pytest.mark.django_db
def test_the_models_agree_with_the_migrations():
    out = StringIO()
    call_command("makemigrations", "--check", "--dry-run", stdout=out)
    assert "No changes detected" in out.getvalue()


@pytest.mark.django_db(transaction=True)
def test_the_previous_release_with_its_audit_log_migrates_and_the_log_still_verifies(migrator):
    empty = migrator.apply_initial_migration(("calibration", None))  # from an empty database, forward
    assert not any(app in ("calibration", "reports", "audit") for app, _ in empty.models)
    old = migrator.apply_tested_migration(PREVIOUS_RELEASE)
    assert ("audit", "auditevent") not in old.models
    OldCustomer = old.apps.get_model("calibration", "Customer")
    OldEvent = old.apps.get_model("calibration", "AuditEvent")
    OldChain = old.apps.get_model("calibration", "AuditChain")
    customer = OldCustomer.objects.create(name="Before the audit app")
    created_at = timezone.now()
    data = {"action": "created"}
    digest = log.content_hash(event_id=1, created_at=created_at, kind="record", username="tech",
                              object_type="calibration.customer", object_id=str(customer.pk), data=data,
                              previous_hash=log.GENESIS, key_id=log.current_key_id())
    OldEvent.objects.create(id=1, created_at=created_at, kind="record", username="tech",
                            object_type="calibration.customer", object_id=str(customer.pk), data=data,
                            previous_hash=log.GENESIS, hash=digest, key_id=log.current_key_id())
    OldChain.objects.create(pk=1, last_id=1, last_hash=digest)

    latest = migrator.apply_tested_migration(LATEST)

    # The same rows, now the audit app's: nothing moved, the chain verifies and grows.
    assert latest.apps.get_model("audit", "AuditEvent")._meta.db_table == "calibration_auditevent"
    assert Customer.objects.get().name == "Before the audit app"
    assert AuditEvent.objects.get(id=1).hash == digest
    # the migrations seal the records that were there (audit/0003, 0006): the customer is sealed now
    assert list(AuditEvent.objects.exclude(id=1).values_list("kind", "object_type")) == [
        ("seal", "calibration.customer")]
    assert log.verify() == []
    log.record(AuditEvent.Kind.RECORD, username="tech", data={"action": "after the move"})
    assert log.verify() == [] and AuditEvent.objects.count() == 3


@pytest.mark.django_db(transaction=True)
def test_the_files_migration_moves_bytes_from_the_database_into_the_storage(migrator, seed_dir, settings):
    """calibration 0008 with the storage code it carries: each file's bytes under its SHA-256, the row and
    its history pointing to them."""
    migrator.apply_initial_migration(("calibration", None))
    old = migrator.apply_tested_migration([("calibration", "0007_more_history"), ("reports", "0003_more_history")])
    calibrator = old.apps.get_model("calibration", "Calibrator").objects.create(name="Old", serial="OLD-1")
    content = (seed_dir / "calibrator.csv").read_bytes()
    row = old.apps.get_model("calibration", "CalibratorConfiguration").objects.create(
        calibrator=calibrator, file_name="calibrator.csv", content=content,
        sha256=hashlib.sha256(content).hexdigest())
    old.apps.get_model("calibration", "HistoricalCalibratorConfiguration").objects.create(
        id=row.pk, calibrator_id=calibrator.pk, file_name=row.file_name, sha256=row.sha256,
        created_at=row.created_at, history_date=row.created_at, history_type="+")

    migrator.apply_tested_migration(LATEST)

    configuration = CalibratorConfiguration.objects.get(calibrator__serial="OLD-1")
    assert configuration.stored_as == f"calibrators/{configuration.sha256[:2]}/{configuration.sha256}.csv"
    assert configuration.content == content == (Path(settings.MEDIA_ROOT) / configuration.stored_as).read_bytes()
    assert configuration.history.get().stored_as == configuration.stored_as


def newest_facts(obj) -> dict:
    return AuditEvent.objects.filter(kind="seal", object_type=log.object_type(type(obj)), object_id=str(obj.pk)
                                     ).order_by("-id").first().data["facts"]


@pytest.mark.django_db(transaction=True)
def test_the_dcc_uuid_migration_gives_every_issued_row_its_own_and_changes_no_stored_file(migrator, settings):
    """reports 0014, calibration 0036 and audit 0013 (#33, 5): every certificate row keeps its row and its stored
    PDF and DCC byte for byte, gets a UUID of its own (its history rows the same), the customer keeps its address
    as printed, and each record's seal takes the new facts, so that verify_audit finds nothing changed."""
    from audit import seals
    from common import storage

    migrator.apply_initial_migration(("calibration", None))
    old = migrator.apply_tested_migration([("calibration", "0035_platen_flatness_bounded"),
                                           ("reports", "0013_decision_requested"), ("audit", "0012_decision_kinds")])
    model = old.apps.get_model
    user = model("auth", "User").objects.create(username="signatory")
    customer = model("calibration", "Customer").objects.create(name="Aero Survey", address="1 Field Road\nTown")
    camera = model("calibration", "Camera").objects.create(customer=customer, make="Wild", model="RC8", serial="1",
                                                           nominal_focal_length_mm="152.400")
    calibrator = model("equipment", "Calibrator").objects.create(name="Old", serial="OLD-1")
    configuration = model("equipment", "CalibratorConfiguration").objects.create(
        calibrator=calibrator, file_name="calibrator.csv", stored_as="calibrators/x.csv", sha256="0" * 64)
    calibration = model("calibration", "Calibration").objects.create(camera=camera, configuration=configuration)
    files = {}
    for revision in (0, 1):
        pdf, document = f"%PDF-1.7 revision {revision}".encode(), f"<dcc revision='{revision}'/>".encode()
        names = []
        for data, suffix in ((pdf, ".pdf"), (document, ".dcc.xml")):
            digest = hashlib.sha256(data).hexdigest()
            names.append((storage.name_for("certificates", digest, suffix), digest, data))
            storage.put(names[-1][0], data, digest)
        row = model("reports", "Certificate").objects.create(
            number="CAL-2026-0001", revision=revision, calibration=calibration, customer=customer,
            stored_as=names[0][0], sha256=names[0][1], dcc_stored_as=names[1][0], dcc_sha256=names[1][1],
            issued_at=timezone.now(), signatory=user, signatory_role="Signatory",
            superseded_at=timezone.now() if revision == 0 else None)
        model("reports", "HistoricalCertificate").objects.create(
            id=row.pk, number=row.number, revision=revision, calibration_id=calibration.pk, customer_id=customer.pk,
            stored_as=row.stored_as, sha256=row.sha256, dcc_stored_as=row.dcc_stored_as, dcc_sha256=row.dcc_sha256,
            issued_at=row.issued_at, signatory_id=user.pk, signatory_role=row.signatory_role,
            history_date=row.issued_at, history_type="+")
        seals.seal(row)
        files[row.pk] = names
    seals.seal(customer)

    migrator.apply_tested_migration([("calibration", "0036_customer_address_parts"),
                                     ("reports", "0014_certificate_dcc_uuid"),
                                     ("audit", "0013_seal_dcc_uuid_and_address_parts")])

    from calibration.models import Customer
    from reports.models import Certificate

    rows = list(Certificate.objects.order_by("revision"))
    assert [r.revision for r in rows] == [0, 1]
    assert len({r.dcc_uuid for r in rows}) == 2 and all(r.dcc_uuid.version == 4 for r in rows)
    for row in rows:
        (pdf_name, pdf_digest, pdf), (dcc_name, dcc_digest, document) = files[row.pk]
        assert (row.stored_as, row.sha256, row.dcc_stored_as, row.dcc_sha256) == (pdf_name, pdf_digest, dcc_name,
                                                                                   dcc_digest)
        assert row.pdf == pdf and row.dcc == document  # read back through their SHA-256: unchanged
        assert [h.dcc_uuid for h in row.history.all()] == [row.dcc_uuid]
        assert seals.unsealed(row) == [] and newest_facts(row)["dcc_uuid"] == str(row.dcc_uuid)  # audit 0013
    kept = Customer.objects.get()
    assert (kept.address, kept.street, kept.country) == ("1 Field Road\nTown", "", "")
    assert seals.unsealed(kept) == [] and newest_facts(kept)["street"] == ""
    assert not [p for p in seals.check() if p.startswith(("certificate", "customer"))]
    assert log.verify() == []
