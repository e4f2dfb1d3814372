"""Every edit form of the app, opened in a real browser and saved unchanged, leaves its record as it was
(issue #31, 1): a value the browser cannot read (a date in the locale's format in an ``<input type="date">``)
shows empty and would be saved empty."""

import datetime

import pytest
from django.contrib.auth.models import User
from django.core.management import call_command
from django.utils import timezone

from audit.models import AuditEvent
from calibration import services
from calibration.models import Calibration, Camera, Customer, Specification
from equipment.models import Calibrator, Equipment

# Date inputs whose value the browser dropped (it reads only YYYY-MM-DD), or that show empty
DROPPED_DATES = """() => [...document.querySelectorAll("input[type=date]")]
    .filter((e) => e.getAttribute("value") !== null && e.value !== e.getAttribute("value"))
    .map((e) => `${e.name}=${e.getAttribute("value")}`)"""


def snapshot(obj) -> dict:
    obj.refresh_from_db()
    return {field.attname: getattr(obj, field.attname) for field in obj._meta.concrete_fields}


def log_in(page, live_server, username):
    page.goto(f"{live_server.url}/accounts/login/")
    page.fill("input[name=username]", username)
    page.fill("input[name=password]", "calibrate")
    page.click("button[type=submit]")
    page.wait_for_selector("h1")


@pytest.fixture
def lab(transactional_db):
    call_command("load_demo", verbosity=0)
    draft = Calibration.objects.get(status="in_progress")
    tech = User.objects.get(username="tech")
    # figures a page could round on the way back (an outside tester's: 56.1234567 came back as 56.1235)
    services.record_update(obj=draft, user=tech, fields={"resolving_power": [
        {"beta_deg": 0.0, "radial_lpmm": 56.1234567, "tangential_lpmm": 1234567.0},
        {"beta_deg": 7.5, "radial_lpmm": 1e-05, "tangential_lpmm": 50.0}]})
    services.specification_record(calibration=draft, fields={
        "rule": "simple", "agreed_with": "survey@example.org", "cfl_min_mm": 153.2, "cfl_max_mm": 153.4,
        "distortion_max_um": 10.0}, user=User.objects.get(username="tech"))
    return draft


def edit_pages(draft):
    """(who, the edit page, the record it edits) for every edit form of the app."""
    camera = draft.camera
    return [
        ("tech", f"/calibrations/{draft.pk}/edit/", draft),
        ("tech", f"/calibrations/{draft.pk}/specification/", Specification.objects.get(calibration=draft)),
        ("tech", f"/cameras/{camera.pk}/edit/", Camera.objects.get(pk=camera.pk)),
        ("tech", f"/customers/{camera.customer_id}/edit/", Customer.objects.get(pk=camera.customer_id)),
        ("labadmin", f"/calibrators/{draft.configuration.calibrator_id}/edit/",
         Calibrator.objects.get(pk=draft.configuration.calibrator_id)),
        *[("labadmin", f"/equipment/{item.pk}/edit/", item) for item in Equipment.objects.order_by("pk")],
    ]


def test_every_edit_form_saved_unchanged_changes_nothing(page, live_server, lab):
    draft = lab
    assert draft.received_on and draft.calibrated_on and draft.comparator_id  # what a broken save would lose
    signed_in = None
    for who, url, record in edit_pages(draft):
        if who != signed_in:
            page.context.clear_cookies()
            log_in(page, live_server, who)
            signed_in = who
        before, events = snapshot(record), AuditEvent.objects.count()
        page.goto(live_server.url + url)
        assert page.evaluate(DROPPED_DATES) == [], url
        if record is draft:  # the calibration's dates are there to see
            assert page.locator("[name=received_on]").input_value() == f"{draft.received_on:%Y-%m-%d}"
            assert page.locator("[name=calibrated_on]").input_value() == f"{draft.calibrated_on:%Y-%m-%d}"
        page.click("form.form button[type=submit]")
        page.wait_for_selector("ul.messages li")
        assert page.locator("ul.messages li").inner_text().startswith("Nothing changed"), url
        assert snapshot(record) == before, url
        assert AuditEvent.objects.count() == events, url  # nothing written, so nothing to audit


def test_the_forms_that_add_records_keep_the_dates_they_show(page, live_server, lab):
    """The authorisation's form starts today, as shown; the equipment certificate's and the calibrator
    configuration's dates are read back as typed."""
    log_in(page, live_server, "labadmin")
    page.goto(f"{live_server.url}/staff/")
    assert page.evaluate(DROPPED_DATES) == []
    today = timezone.localdate()
    assert page.locator("#authorisation-form [name=valid_from]").input_value() == f"{today:%Y-%m-%d}"

    comparator = Equipment.objects.get(kind="comparator")
    page.goto(f"{live_server.url}/equipment/{comparator.pk}/")
    assert page.evaluate(DROPPED_DATES) == []
    page.fill("[name=issuer]", "NMI")
    page.fill("[name=number]", "C-2027-1")
    page.fill("[name=traceability]", "to the SI metre")
    page.fill("[name=calibrated_on]", "2026-12-20")
    page.fill("[name=calibration_due]", "2027-12-20")
    page.set_input_files("[name=file]", files=[{"name": "C-2027-1.pdf", "mimeType": "application/pdf",
                                                "buffer": b"%PDF-1.4\n%%EOF\n"}])
    page.click("button:has-text('Record the certificate')")
    page.wait_for_load_state()
    assert "Recorded the calibration certificate" in page.inner_text("main"), page.inner_text("main")[:1500]
    recorded = comparator.certificates.get(number="C-2027-1")
    assert (recorded.calibrated_on, recorded.calibration_due) == (datetime.date(2026, 12, 20),
                                                                  datetime.date(2027, 12, 20))
