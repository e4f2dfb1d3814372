"""``manage.py load_demo``: a demo laboratory with the seed calibrator and plates 1A and 2B.

Two calibrations of the demo camera: one issued (certificate signed by
``signatory``), one in draft with plates 1A and 2B reduced, to take through review
and issue. Run by ``make run``; never by migrations. Running it again changes
nothing. The demo users exist only here, never in a production database.
"""

import datetime
from decimal import Decimal
from pathlib import Path

from django.conf import settings
from django.contrib.auth.models import User
from django.core.management.base import BaseCommand, CommandError

from accounts import services as staff
from accounts.models import Authorisation
from accounts.roles import CUSTOMER, DEMO_USERS, LAB_ADMIN
from calibration import services
from calibration.models import Camera, Customer
from equipment.models import Calibrator, Equipment
from reports import services as workflow
from reports.models import Certificate, WorkflowEvent

DEMO = Path(__file__).resolve().parents[3] / "calibration" / "demo"
SEED = DEMO / "seed-plate-1A"
# The paper's two plates: 1A at 0 degrees and 2B, its Table 4, the camera turned 180 degrees.
PLATES = (("1A", 0.0, DEMO / "seed-plate-1A"), ("2B", 180.0, DEMO / "seed-plate-2B"))
FIDUCIALS = DEMO / "fiducials"
DEMO_PASSWORD = "calibrate"
DEMO_SUPERUSER = "site"  # the site's superuser: outside the lab's roles, confirms the one administrator's grants
DEMO_CALIBRATOR_SERIAL = "DEMO-MC-01"
DEMO_CAMERA_SERIAL = "DEMO-001"
# Who signs the demo's certificates, as they print it.
DEMO_PEOPLE = {
    "signatory": {"first_name": "Sam", "last_name": "Signer", "title": "Head of the calibration laboratory"},
    "tech": {"first_name": "Terry", "last_name": "Tech"},
    "reviewer": {"first_name": "Robin", "last_name": "Review"},
}
# What the demo's comparator and set-up state of themselves: illustrative values of equipment of this class,
# never chosen to make a check pass (u(r) is the laboratory's 2 um; the model check on the seed plates fails,
# sigma0 1.9, and stays failed until a person decides).
DEMO_CERTIFICATE = "DEMO ONLY: an illustrative calibration certificate of %s. It certifies nothing."
DEMO_BUDGETS = {"scale_ppm": 1.0, "flatness_mm": 0.002, "u_tip_repeat_deg": 2.0 / 3600, "u_temperature_c": 0.5,
                "expansion_ppm_per_k": -3.0, "decentring_mm": 0.002}


def demo_pdf(text: str) -> bytes:
    """A one-page PDF that says ``text`` (ASCII), as an equipment certificate's file of the demo."""
    line = text.replace("\\", "\\\\").replace("(", "\\(").replace(")", "\\)")
    stream = f"BT /F1 11 Tf 56 780 Td ({line}) Tj ET".encode("ascii")
    objects = [b"<< /Type /Catalog /Pages 2 0 R >>", b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
               b"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 595 842] /Contents 4 0 R "
               b"/Resources << /Font << /F1 5 0 R >> >> >>",
               b"<< /Length %d >>\nstream\n%s\nendstream" % (len(stream), stream),
               b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica >>"]
    out, offsets = bytearray(b"%PDF-1.4\n"), []
    for number, body in enumerate(objects, start=1):
        offsets.append(len(out))
        out += b"%d 0 obj\n%s\nendobj\n" % (number, body)
    xref = len(out)
    out += b"xref\n0 %d\n0000000000 65535 f \n" % (len(objects) + 1)
    out += b"".join(b"%010d 00000 n \n" % offset for offset in offsets)
    out += b"trailer\n<< /Size %d /Root 1 0 R >>\nstartxref\n%d\n%%%%EOF\n" % (len(objects) + 1, xref)
    return bytes(out)


def _loaded_whole() -> bool:
    """The demo's last steps are there: its issued certificate and the draft's request for a decision."""
    camera = {"calibration__camera__serial": DEMO_CAMERA_SERIAL}
    return (Certificate.objects.filter(**camera).exists()
            and WorkflowEvent.objects.filter(kind=WorkflowEvent.Kind.DECISION_REQUESTED, **camera).exists())


class Command(BaseCommand):
    help = "Load the demo laboratory: seed calibrator, a customer and camera, plates 1A and 2B reduced, demo users."

    def handle(self, *args, **options):
        if _loaded_whole():
            self.stdout.write("The demo laboratory is already loaded.")
        elif (Calibrator.objects.filter(serial=DEMO_CALIBRATOR_SERIAL).exists()
              or User.objects.filter(username__in=[DEMO_SUPERUSER, *DEMO_USERS]).exists()):
            # each service commits on its own (its transaction is the outermost), so a load that stopped keeps
            # what it made: said, never taken for a demo
            raise CommandError("The demo laboratory was loaded in part: an earlier load stopped before its end. "
                               "Load it into an empty database (make clean, then make run).")
        else:
            self._load()
            self.stdout.write(self.style.SUCCESS("Loaded the demo laboratory: seed calibrator and plates 1A and 2B."))
        self.stdout.write(f"Demo users (password '{DEMO_PASSWORD}'): " + ", ".join(
            f"{name} ({role.lower()})" for name, role in DEMO_USERS.items()
        ))
        self.stdout.write(f"The site's superuser, {DEMO_SUPERUSER} (same password), appointed labadmin and confirms "
                          "the grants of a laboratory with one lab administrator (four eyes); it also opens "
                          "Django's admin site (/admin/), which bypasses the lab's roles.")

    def _load(self):
        users = self._staff()
        calibrator = services.calibrator_create(fields={
            "name": "Multicollimator camera calibrator", "serial": DEMO_CALIBRATOR_SERIAL, "location": "Optics hall"})
        configuration = services.calibrator_configuration_create(
            calibrator=calibrator,
            file=services.UploadedFile("calibrator.csv", (SEED / "calibrator.csv").read_bytes()),
            user=users["tech"],
            traceability="Collimator angles from the seed calibration of Washer (1956); comparator scale, "
                         "plate flatness, tip repeatability, expansion and decentring bound illustrative: demo only",
            # the laboratory's u(r), u(beta) and u(central image) too, so that every input rests on this
            # configuration's record (a demo loaded on a real laboratory's settings is issued as well)
            uncertainties={"u_r_mm": settings.LAB_U_R_MM, "u_beta_deg": settings.LAB_U_BETA_DEG,
                           "u_center_mm": settings.LAB_U_CENTER_MM, **DEMO_BUDGETS},
            calibrated_on=datetime.date(2026, 1, 10), calibration_due=datetime.date(2027, 1, 10),
            certificate={"issuer": "Demo Calibration Services (illustrative)", "number": "DEMO-MC-2026",
                         "file": services.UploadedFile("DEMO-MC-2026.pdf",
                                                       demo_pdf(DEMO_CERTIFICATE % "the calibrator"))},
        )
        equipment = self._equipment(users["labadmin"])
        customer = services.record_create(model=Customer, fields={
            "name": "Demo Aerial Survey Ltd", "address": "1 Airfield Road\nDemo Town", "street": "1 Airfield Road",
            "city": "Demo Town", "country": "US", "contact": "survey@example.org"})
        camera = services.record_create(model=Camera, fields={
            "customer": customer, "make": "Demo Optics", "model": "Survey 6", "serial": DEMO_CAMERA_SERIAL,
            "lens_make": "Demo Optics", "lens_model": "Wide-angle 6 in f/6.3", "lens_serial": "L-001",
            "nominal_focal_length_mm": Decimal("152.400"), "format": "230 x 230 mm", "platen_flatness_mm": 0.0,
            "platen_flatness_evidence": "illustrative: the demo camera's platen taken as flat (demo only, 2026-01-10)"})
        for name, role in DEMO_USERS.items():
            if role == CUSTOMER:
                users[name] = workflow.customer_invite(customer=customer, username=name, password=DEMO_PASSWORD)
        issued = self._calibration(camera, configuration, users["tech"], datetime.date(2026, 11, 2), equipment)
        # The seed's model check fails at the lab's u(r) (sigma0 1.8 with the 2-theta term): the reviewer
        # records the cause and the decision, which the certificate prints. The draft calibration below is
        # left undecided, so that the demo shows the gate (and the reviewer's queue of decisions).
        workflow.model_check_decide(calibration=issued, user=users["reviewer"], decision="issue_scaled", cause=(
            "The residuals keep a difference between the diameters beyond the 2-theta term, the same on both "
            "plates (up to 8 um at 37.5 degrees): a lens asymmetry the model holds only in part. Issued with "
            "the Birge-scaled uncertainty."))
        workflow.calibration_submit(calibration=issued, user=users["tech"])
        workflow.calibration_review(calibration=issued, user=users["reviewer"], accept=True,
                                    comment="Tables 5 and 8 checked against the plate.")
        workflow.certificate_issue(calibration=issued, user=users["signatory"], password=DEMO_PASSWORD)
        draft = self._calibration(camera, configuration, users["tech"], datetime.date(2026, 12, 3), equipment)
        # its model check fails too: the technician asks, and it waits in the reviewer's queue for a decision
        workflow.model_check_request(calibration=draft, user=users["tech"],
                                     note="Plates 1A and 2B reduced; the model check fails as on the issued one.")

    def _staff(self) -> dict:
        """The demo's people, as a laboratory with one lab administrator gets them (four eyes): the site's
        superuser (made with createsuperuser in a real one) appoints the first lab administrator; the lab
        administrator invites the others and grants their work; the superuser confirms each grant."""
        site = User.objects.create_superuser(DEMO_SUPERUSER, password=DEMO_PASSWORD, first_name="Site",
                                             last_name="Operator")
        admin = staff.account_create(username="labadmin", password=DEMO_PASSWORD, roles=(LAB_ADMIN,), user=site)
        users = {"labadmin": admin}
        for name, role in DEMO_USERS.items():
            if role not in (CUSTOMER, LAB_ADMIN):
                users[name] = staff.account_create(username=name, password=DEMO_PASSWORD, roles=(role,),
                                                      user=admin, **DEMO_PEOPLE.get(name, {}))
        for grant in Authorisation.objects.filter(awaiting_confirmation=True).order_by("pk"):
            staff.authorisation_confirm(authorisation=grant, user=site)
        return users

    def _equipment(self, admin) -> dict:
        """The demo's comparator and thermometer, each with an illustrative certificate (it states no figure:
        the budget keeps the configuration's values)."""
        found = {}
        for kind, name, serial, traceability in (
                ("comparator", "Demo stereo comparator", "DEMO-CMP-1", "to the SI metre (illustrative)"),
                ("thermometer", "Demo Pt100 thermometer", "DEMO-T-1", "to ITS-90 (illustrative)")):
            item = services.record_create(model=Equipment, fields={"kind": kind, "name": name, "serial": serial,
                                                                   "location": "Optics hall"}, user=admin)
            services.equipment_certificate_create(
                equipment=item, user=admin, file=services.UploadedFile(f"{serial}-2026.pdf",
                                                                       demo_pdf(DEMO_CERTIFICATE % name)),
                fields={"issuer": "Demo Calibration Services (illustrative)", "number": f"{serial}-2026",
                        "calibrated_on": datetime.date(2026, 1, 15), "calibration_due": datetime.date(2027, 1, 15),
                        "traceability": traceability})
            found[kind] = item
        return found

    def _calibration(self, camera, configuration, technician, day, equipment):
        calibration = services.calibration_create(fields={
            "camera": camera, "configuration": configuration, "received_on": day - datetime.timedelta(days=2),
            "calibrated_on": day, "temperature_c": 20.5, **equipment}, technician=technician, user=technician)
        # The paper's plates 1A and 2B (its Table 4, the check negative turned 180 degrees); their
        # fiducial files are made up (calibration/demo/fiducials/README.md).
        for label, orientation, folder in PLATES:
            notes = "Washer (1956), Table 4: the check negative" if label == "2B" else ""
            plate = services.plate_create(calibration=calibration, label=label, orientation_deg=orientation,
                                          notes=notes, user=technician)
            files = [services.UploadedFile(name, (folder / name).read_bytes()) for name in ("I-II.csv", "III-IV.csv")]
            fiducials = FIDUCIALS / f"{label}-fiducials.csv"  # illustrative (fiducials/README.md)
            services.rtables_upload(plate=plate, user=technician,
                                    files=files + [services.UploadedFile(fiducials.name, fiducials.read_bytes())])
        return calibration
