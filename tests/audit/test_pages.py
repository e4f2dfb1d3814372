"""The auditor's pages: search the event log, export it safely, and read a record's timeline."""

import csv
import datetime
import io
import re

from django.urls import reverse

from audit import log as audit
from audit.models import AuditEvent
from calibration import services
from tests.factories import grant


def test_events_are_searchable_by_user_kind_date_and_object(client, technician, plate, seed_files):
    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    client.force_login(grant(technician, "Auditor"))
    url = reverse("audit:events")
    page = client.get(url, {"kind": "upload"}).context["page"]
    assert [e.kind for e in page.object_list] == ["upload", "upload"]
    assert client.get(url, {"user": "nobody"}).context["page"].paginator.count == 0
    rtable_id = AuditEvent.objects.filter(kind="upload").first().object_id
    found = client.get(url, {"object_type": "calibration.rtable", "object_id": rtable_id}).context["page"]
    assert {e.object_id for e in found.object_list} == {rtable_id}  # its upload and its seals
    # sealed when it is stored and again with its measurements, inserted in bulk after it
    assert sorted(e.kind for e in found.object_list) == ["seal", "seal", "upload"]
    assert client.get(url, {"from": "2000-01-01", "to": "2000-12-31"}).context["page"].paginator.count == 0
    assert client.get(url, {"from": "not-a-date"}).status_code == 200


def test_csv_export_neutralises_formulas(client, technician):
    audit.record(AuditEvent.Kind.LOGIN_FAILED, username="=HYPERLINK(\"http://x\")", data={"note": "+1"})
    audit.record(AuditEvent.Kind.LOGIN_FAILED, username="@SUM(A1)")
    client.force_login(grant(technician, "Auditor"))
    response = client.get(reverse("audit:events-csv"))
    assert response["Content-Type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(response.content.decode())))
    assert rows[0][:4] == ["id", "created_at_utc", "kind", "user"]
    users = {row[3] for row in rows[1:]}
    assert "'=HYPERLINK(\"http://x\")" in users and "'@SUM(A1)" in users
    assert not any(cell.startswith(("=", "+", "-", "@")) for row in rows[1:] for cell in row)
    import json

    data = [json.loads(row[6]) for row in rows[1:] if row[6]]  # the data column is JSON, not a Python repr
    assert {"note": "+1"} in data


def test_csv_export_neutralises_a_formula_after_a_separator(client, technician):
    """Opened in a locale that splits on ';' (or ',', a tab), "x;=cmd|..." would run its second cell."""
    from audit.views import neutralised

    audit.record(AuditEvent.Kind.LOGIN_FAILED, username="x;=cmd|' /C calc'!A0", data={"dx": [1, -2, +3.5]})
    client.force_login(grant(technician, "Auditor"))
    rows = list(csv.reader(io.StringIO(client.get(reverse("audit:events-csv")).content.decode())))
    import json

    for row in rows[1:]:
        for cell in row:
            for part in re.split(r"[;,\t]", cell):
                assert not part.lstrip().startswith(("=", "@")), cell
    assert "x;'=cmd|' /C calc'!A0" in {row[3] for row in rows[1:]}
    assert {"dx": [1, -2, 3.5]} in [json.loads(row[6]) for row in rows[1:] if row[6]]  # numbers stay numbers
    assert neutralised("a,-cmd") == "a,'-cmd" and neutralised("a, +HYPERLINK(x)") == "a, '+HYPERLINK(x)"
    assert neutralised("1;2;-3") == "1;2;-3"


def test_the_events_page_shows_data_as_json_and_links_objects(client, technician, plate, seed_files):
    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    client.force_login(grant(technician, "Auditor"))
    html = client.get(reverse("audit:events")).content.decode()
    assert '<pre class="event-data">{\n &quot;cfl_criterion&quot;: &quot;balanced&quot;,' in html  # JSON, sorted
    assert "{'" not in html  # no Python dict repr
    # the object by its name, its table and id in the link's title (#31, 8: "calibration.plate 3")
    assert f'<a href="/plates/{plate.pk}/" title="calibration.plate {plate.pk}">Plate 1A</a>' in html
    assert f'>{plate.calibration}</a>' in html and f">calibration.plate {plate.pk}<" not in html


def test_the_dashboard_links_objects_and_the_timeline_holds_the_files_events(client, issued, people):
    """Issue #22, 11: objects read "reports.certificate 4", unlinked; timelines left out fiducial uploads."""
    from calibration import services as lab
    from reports import services as workflow
    from tests.factories import LAB_ADMIN, fiducial_file, make_user

    client.force_login(make_user("labadmin", LAB_ADMIN))
    page = client.get(reverse("dashboard")).content.decode()
    timeline = reverse("audit:timeline", args=["certificate", issued.pk])
    assert f'<a href="{timeline}">certificate {issued.number}</a>' in page
    revision = workflow.amendment_open(certificate=issued, user=people["tech"], reason="add the fiducial file")
    lab.rtables_upload(plate=revision.plates.get(), files=[fiducial_file("1A")], user=people["tech"])
    response = client.get(reverse("audit:timeline", args=["calibration", revision.pk]))
    kinds = [(e.kind, e.object_type) for e in response.context["events"]]
    assert ("upload", "calibration.fiducialfile") in kinds and ("reduction", "calibration.reduction") not in kinds
    assert "Fiducial file 1A-fiducials.csv (plate 1A)" in response.content.decode()


def test_the_timeline_shows_who_changed_what(client, technician, plate, seed_files):
    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    client.force_login(grant(technician, "Auditor"))
    calibration = plate.calibration
    client.post(reverse("calibration:calibration-edit", args=[calibration.pk]), {
        "camera": calibration.camera_id, "configuration": calibration.configuration_id, "temperature_c": "21.5",
        "notes": "re-measured"})
    response = client.get(reverse("audit:timeline", args=["calibration", calibration.pk]))
    html = response.content.decode()
    assert response.status_code == 200
    changed = [e for e in response.context["entries"] if e["type"] == "changed"]
    assert any(("temperature_c", 20.5, 21.5) in e["changes"] for e in changed)
    assert "R-table I-II.csv (plate 1A)" in html
    camera = client.get(reverse("audit:timeline", args=["camera", calibration.camera_id]))
    assert camera.status_code == 200 and "Reduction" in camera.content.decode()
    assert client.get(reverse("audit:timeline", args=["nothing", 1])).status_code == 404


def test_a_certificate_timeline_lists_its_revisions_and_events(client, db, seed_dir):
    from reports import services as workflow
    from tests.factories import PASSWORD, accepted, make_user, new_calibration

    people = {"tech": make_user("tech2", "Technician"), "reviewer": make_user("rev2", "Reviewer"),
              "signatory": make_user("sig2", "Signatory")}
    configuration = services.calibrator_configuration_create(
        calibrator=__import__("equipment.models", fromlist=["Calibrator"]).Calibrator.objects.create(
            name="C", serial="C-T"),
        file=services.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()),
        uncertainties={"expansion_ppm_per_k": 0.0}, calibrated_on=datetime.date(2026, 1, 10),
        calibration_due=datetime.date(2027, 1, 10))  # in calibration on the calibration's date
    calibration = accepted(new_calibration(configuration, seed_dir, people["tech"]), people)
    certificate = workflow.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    workflow.certificate_amend(certificate=certificate, user=people["signatory"], password=PASSWORD, reason="typo")
    client.force_login(make_user("aud", "Auditor"))
    response = client.get(reverse("audit:timeline", args=["certificate", certificate.pk]))
    assert response.status_code == 200
    html = response.content.decode()
    assert f"{certificate.number} amendment 1" in html
    assert "Certificate issued" in html and "Certificate amended" in html
    assert any(("superseded_at", None) == c[:2] for e in response.context["entries"] for c in e["changes"])


def test_state_changes_need_the_csrf_token(technician, plate):
    from django.test import Client

    client = Client(enforce_csrf_checks=True)
    client.force_login(technician)
    for url in (reverse("calibration:plate-upload", args=[plate.pk]), reverse("calibration:customer-new"),
                reverse("reports:submit", args=[plate.calibration.pk]), reverse("logout")):
        assert client.post(url, {}).status_code == 403, url


def test_a_timeline_names_a_status_as_its_pages_do(client, technician, plate, seed_files):
    from reports import services as workflow
    from tests.factories import REVIEWER, decided, make_user

    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    decided(plate.calibration, {"reviewer": make_user("decider", REVIEWER)})
    workflow.calibration_submit(calibration=plate.calibration, user=technician)
    client.force_login(grant(technician, "Auditor"))
    html = client.get(reverse("audit:timeline", args=["calibration", plate.calibration_id])).content.decode()
    assert "<strong>status</strong>: In progress → Submitted for review" in html
    assert "in_progress" not in html


def test_a_certificates_timeline_merges_its_calibrations_events_with_names_and_links(client, issued, people):
    """#31, 8: the certificate's timeline held only its revisions' rows; a revision opened read "Certificate
    amended"; objects and related records read as ids ("reports.certificate 3", "comparator: 1 → 3")."""
    from common import events
    from equipment.models import Equipment
    from reports import services as workflow
    from tests.factories import PASSWORD, a_comparator, accepted, fiducial_file, make_user

    revision = workflow.amendment_open(certificate=issued, user=people["tech"], reason="add the fiducial file")
    old_comparator = revision.comparator
    new_comparator = a_comparator("PK-9", user=people["tech"])
    services.record_update(obj=revision, fields={"comparator": new_comparator}, user=people["tech"])
    services.rtables_upload(plate=revision.plates.get(), files=[fiducial_file("1A")], user=people["tech"])
    services.specification_record(calibration=revision, user=people["tech"], fields={
        "rule": "simple", "agreed_with": "Aero Survey, order 77", "cfl_min_mm": 150.0})
    amendment = workflow.certificate_issue(calibration=accepted(revision, people), user=people["signatory"],
                                           password=PASSWORD)
    client.force_login(make_user("aud3", "Auditor"))
    response = client.get(reverse("audit:timeline", args=["certificate", amendment.pk]))
    html = response.content.decode()
    kinds = [e.kind for e in response.context["events"]]
    # both calibrations' steps, in order: reduced, decided, submitted, reviewed, issued, opened, amended
    for kind in ("reduction", "model_check_decided", "review", "submission", "issue", "revision_opened",
                 "amendment"):
        assert kind in kinds, kind
    assert kinds.index("revision_opened") < kinds.index("amendment")
    assert "Revision opened by tech" in html
    opened = next(e for e in response.context["events"] if e.kind == "revision_opened")
    assert opened.object_name == f"certificate {issued.number}"
    assert f'<a href="{reverse("audit:timeline", args=["certificate", issued.pk])}">certificate {issued.number}</a>' \
        in html
    assert f'<a href="{revision.get_absolute_url()}">{revision}</a>' in html  # the revision's own events, linked
    # a related record by its name, not its id
    change = next(c for e in response.context["entries"] for c in e["changes"] if c[0] == "comparator")
    assert old_comparator is None and change[1:] == (None, str(new_comparator))
    assert isinstance(new_comparator, Equipment) and f"<strong>comparator</strong>: – → {new_comparator}" in html
    assert re.search(r"#\d+ \d{4}-\d\d-\d\d \d\d:\d\d:\d\d — Revision opened", html)  # to the second
    # the customer's specification is the certificate's too; a decision reads as one, not as a review
    assert any(e.object_type == "calibration.specification" for e in response.context["events"])
    assert any(entry["record"].startswith("Specification of") for entry in response.context["entries"])
    assert "Model check decided by reviewer" in html
    assert html.count("Review by reviewer") == kinds.count("review")  # a review is a review, and only that
    # a time among the changes to the second, in UTC, not as stored
    superseded = next(c for e in response.context["entries"] for c in e["changes"] if c[0] == "superseded_at")
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC", superseded[2])
    # a plate's file by its name and plate, as the changes name it
    assert "R-table I-II.csv (plate 1A)" in html and "r table" not in html
    # no event's data dumped here: each links to its rows of the log, where it is folded
    assert "&quot;" not in html and "its data in the log" in html

    # events recorded before their kinds existed read as what they were; the stored events stay as they are
    with __import__("django.db", fromlist=["transaction"]).transaction.atomic():
        earlier = events.record(events.EventKind.AMENDMENT, user=people["tech"], obj=issued, data={
            "action": "revision opened", "number": issued.number})
        decision = events.record(events.EventKind.REVIEW, user=people["reviewer"], obj=revision, data={
            "model_check_decision": "issue_scaled", "cause": "as before"})
    page = client.get(reverse("audit:events"), {"kind": "review"}).content.decode()
    row = page[page.index(f'<td class="num">{decision.pk}</td>'):]
    assert "Model check decided" in row[:row.index("</tr>")]
    assert AuditEvent.objects.get(pk=decision.pk).kind == "review"
    page = client.get(reverse("audit:events"), {"kind": "amendment"}).content.decode()
    stored = AuditEvent.objects.get(pk=earlier.pk)
    assert stored.kind == "amendment"
    row = page[page.index(f'<td class="num">{stored.pk}</td>'):]
    assert row[:row.index("</tr>")].count("Revision opened") == 1
