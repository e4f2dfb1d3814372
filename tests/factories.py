"""The one test world: the lab's people, records and workflow steps as plain functions.

Fixtures (tests/conftest.py) and tests build what they need from these, so a
record is made the same way everywhere, through the services where the
application itself writes it.
"""

import datetime
from contextlib import contextmanager
from decimal import Decimal
from pathlib import Path

from django.contrib.auth.models import Group, User
from django.db import transaction
from django.test import override_settings

from accounts.models import Authorisation
from accounts.roles import AUDITOR, CUSTOMER, DEMO_USERS, LAB_ADMIN, REVIEWER, ROLE_WORK, SIGNATORY, TECHNICIAN
from calibration import services as lab
from calibration.models import Camera, Customer
from equipment.models import Calibrator, Equipment
from reports import services as workflow

__all__ = ["AUDITOR", "CUSTOMER", "DEMO_USERS", "LAB_ADMIN", "REVIEWER", "SIGNATORY", "TECHNICIAN", "PASSWORD",
           "SEED", "SEED_2B", "FIDUCIALS", "fiducial_file",
           "make_user", "grant", "people", "lab_configuration", "seed_files", "new_camera", "new_calibration",
           "accepted", "decided", "issue", "a_calibrator", "a_comparator", "invitation_link", "accept_invitation",
           "module_world", "once",
           "SEED_DECISION", "AUTHORISED_FROM"]

SEED = Path(__file__).resolve().parent.parent / "calibration" / "demo" / "seed-plate-1A"
SEED_2B = SEED.parent / "seed-plate-2B"  # the paper's Table 4: the same camera turned 180 degrees
FIDUCIALS = SEED.parent / "fiducials"  # the demo's illustrative fiducial files of plates 1A and 2B
PASSWORD = "sign-here-2026"  # every test user's; the signatory signs with it


def once() -> dict[str, str]:
    """The one-time token a page's slow form carries (common/once.py), for a test that posts it."""
    from common import once as tokens

    return {tokens.FIELD: tokens.new_token()}


def make_user(name: str, *roles: str) -> User:
    user = User.objects.create_user(name, password=PASSWORD, first_name=name.capitalize(), last_name="Tester")
    return grant(user, *roles)


# The day from which the test world's people are authorised for their roles' work.
AUTHORISED_FROM = datetime.date(2020, 1, 1)


def grant(user: User, *roles: str) -> User:
    """Give a user more roles (one person may hold several), each with its work authorised from 2020 on, as a
    lab administrator would record it."""
    for role in roles:
        user.groups.add(Group.objects.get_or_create(name=role)[0])
        if role in ROLE_WORK:
            Authorisation.objects.get_or_create(user=user, work=ROLE_WORK[role],
                                                defaults={"valid_from": AUTHORISED_FROM})
    if hasattr(user, "_lab_roles"):
        del user._lab_roles
    return user


def people() -> dict[str, User]:
    return {"tech": make_user("tech", TECHNICIAN), "reviewer": make_user("reviewer", REVIEWER),
            "signatory": make_user("signatory", SIGNATORY), "both": make_user("both", TECHNICIAN, REVIEWER)}


def seed_files(seed_dir: Path = SEED) -> list[lab.UploadedFile]:
    return [lab.UploadedFile(name, (seed_dir / name).read_bytes()) for name in ("I-II.csv", "III-IV.csv")]


def lab_configuration(seed_dir: Path = SEED, *, serial="SEED-R", user=None):
    """A calibrator with the seed plate's configuration."""
    calibrator = lab.calibrator_create(fields={"name": "Seed calibrator", "serial": serial}, user=user)
    return lab.calibrator_configuration_create(
        calibrator=calibrator, file=lab.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()),
        traceability="Calibration report MC-2025-17", user=user,
        # the plates' glass less the comparator's glass scale: stated, so that 20.5 degC is corrected by it
        uncertainties={"expansion_ppm_per_k": 0.0}, calibrated_on=datetime.date(2026, 1, 10),
        calibration_due=datetime.date(2027, 1, 10), certificate={
            "issuer": "Calibrator Services Ltd", "number": "MC-2025-17",
            "file": lab.UploadedFile("MC-2025-17.pdf", b"%PDF-1.4 the calibrator's certificate, as received\n%%EOF\n")},
    )


def new_camera(*, customer_name="Aero Survey", serial="4711", user=None) -> Camera:
    """The camera ``serial`` of the customer ``customer_name``, recorded the first time it is asked for."""
    customer = Customer.objects.filter(name=customer_name).first() or lab.record_create(
        model=Customer, fields={"name": customer_name}, user=user)
    return Camera.objects.filter(customer=customer, serial=serial).first() or lab.record_create(
        model=Camera, fields={"customer": customer, "make": "Wild", "model": "RC8", "serial": serial,
                              "nominal_focal_length_mm": Decimal("152.400")}, user=user)


def fiducial_file(label: str) -> lab.UploadedFile:
    """The demo's fiducial file for a plate: 2B's for a ``B`` plate (turned 180°), else 1A's."""
    path = FIDUCIALS / ("2B-fiducials.csv" if label.endswith("B") else "1A-fiducials.csv")
    return lab.UploadedFile(f"{label}-fiducials.csv", path.read_bytes())


def new_calibration(configuration, seed_dir: Path = SEED, user=None, *, customer_name="Aero Survey", serial="4711",
                    plates=("1A",), upload=True, fiducials=False, temperature_c=20.5):
    """A calibration in progress with its plates (``B`` plates turned 180°), their r-tables uploaded and reduced
    (and with ``fiducials`` each plate's fiducial file). From the seed folder, a ``B`` plate's r-tables are
    plate 2B's; from another folder, that folder's."""
    camera = new_camera(customer_name=customer_name, serial=serial, user=user)
    calibration = lab.calibration_create(fields={
        "camera": camera, "configuration": configuration, "received_on": datetime.date(2026, 12, 1),
        "calibrated_on": datetime.date(2026, 12, 2), "temperature_c": temperature_c}, technician=user, user=user)
    for label in plates:
        plate = lab.plate_create(calibration=calibration, label=label,
                                 orientation_deg=180.0 if label.endswith("B") else 0.0, user=user)
        if upload:
            folder = SEED_2B if seed_dir == SEED and label.endswith("B") else seed_dir
            lab.rtables_upload(plate=plate, user=user,
                               files=seed_files(folder) + ([fiducial_file(label)] if fiducials else []))
    return calibration


# What a reviewer records when the seed's model check fails (the lens's diameters differ beyond the model):
# the calibrations of the tests that go on to issue take this decision, as a laboratory would.
SEED_DECISION = ("The residuals keep a difference between the diameters, the same on every plate: a lens "
                 "asymmetry the model holds only in part; issued with the data's own scatter.")


def decided(calibration, people):
    """The reviewer's decision on a failed model check, when the calibration's check fails."""
    from reports.certification import certified_figures

    if certified_figures(calibration)["model_check"]["failed"]:
        workflow.model_check_decide(calibration=calibration, user=people["reviewer"], cause=SEED_DECISION,
                                    decision="issue_scaled")
    return calibration


def accepted(calibration, people):
    decided(calibration, people)
    workflow.calibration_submit(calibration=calibration, user=people["tech"])
    workflow.calibration_review(calibration=calibration, user=people["reviewer"], accept=True)
    calibration.refresh_from_db()
    return calibration


def issue(calibration, people):
    return workflow.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                      password=PASSWORD)


def a_comparator(serial: str = "PK-1", user=None, **stated) -> Equipment:
    """A comparator with one calibration certificate, in force from 2026-01-15 to 2027-01-15 (``stated``: the
    certificate's fields, e.g. repeatability_mm)."""
    comparator = lab.record_create(model=Equipment, fields={"kind": "comparator", "name": "Zeiss PK 1",
                                                             "serial": serial}, user=user)
    lab.equipment_certificate_create(equipment=comparator, user=user, file=lab.UploadedFile(
        f"{serial}-certificate.pdf", b"%PDF-1.4 the comparator's certificate, as received\n%%EOF\n"), fields={
        "issuer": "National Metrology Institute", "number": f"NMI-{serial}", "traceability": "to the SI metre "
        "through the NMI's laser interferometer", "calibrated_on": datetime.date(2026, 1, 15),
        "calibration_due": datetime.date(2027, 1, 15), **stated})
    return comparator


def invitation_link(email: str) -> str:
    """The set-password link of the last invitation mailed to ``email`` (Django's test outbox)."""
    import re

    from django.core import mail

    sent = [message for message in mail.outbox if email in message.to]
    assert sent, f"no invitation was mailed to {email}"
    return re.search(r"https?://\S+/accounts/invitation/\S+", sent[-1].body).group(0)


def accept_invitation(client, link: str) -> str:
    """Use an invitation ``link`` as its page does (its fragment's token posted): the set-password address."""
    from urllib.parse import urlsplit

    parts = urlsplit(link)
    response = client.post(parts.path, {"token": parts.fragment})
    assert response.status_code == 302, response.content.decode()[:500]
    return response["Location"]


def a_calibrator(serial: str, user=None) -> Calibrator:
    return lab.calibrator_create(fields={"name": f"Calibrator {serial}", "serial": serial}, user=user)


@contextmanager
def module_world(django_db_blocker, media):
    """Where a module-scoped world is built: the database unblocked, the stored files in ``media``, and
    one transaction rolled back at the end (each test runs in a savepoint inside it)."""
    with django_db_blocker.unblock(), override_settings(MEDIA_ROOT=media), rolled_back():
        yield


@contextmanager
def rolled_back():
    """A transaction rolled back at its end, marked as Django's TestCase marks its own (setUpTestData): the
    services' outermost transactions (``atomic(durable=True)``) run inside it as they run inside a test."""
    block = transaction.atomic()
    block._from_testcase = True
    with block:
        try:
            yield
        finally:
            transaction.set_rollback(True)
