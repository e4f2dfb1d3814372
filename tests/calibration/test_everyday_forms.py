"""The everyday forms as a technician meets them (#31, 12): a new calibration dated today with the laboratory's
only comparator and thermometer chosen, placeholders that cannot be taken for data, a search that says it finds
certificate numbers, a reduced plate's upload box folded under its result, and a revision's copied files shown
with the time and person that first uploaded them."""

import datetime
import re
import subprocess

import pytest
from django.urls import reverse
from django.utils import timezone

from calibration import services as lab
from equipment.models import Equipment
from reports import drafts
from reports import services as workflow
from tests.factories import a_comparator, issue, new_calibration, seed_files


def selected(html: str, name: str) -> list[str]:
    select = html[html.index(f'name="{name}"'):]
    select = select[:select.index("</select>")]
    return re.findall(r'<option value="(\d+)" selected>', select)


def test_a_new_calibration_is_dated_today_and_takes_the_labs_only_comparator_and_thermometer(client, lab_setup,
                                                                                               people):
    comparator = a_comparator(user=people["tech"])
    thermometer = lab.record_create(model=Equipment, fields={"kind": "thermometer", "name": "Pt100",
                                                              "serial": "T-1"}, user=people["tech"])
    client.force_login(people["tech"])
    html = client.get(reverse("calibration:calibration-new")).content.decode()
    today = timezone.localdate().isoformat()
    for name in ("received_on", "calibrated_on"):
        assert re.search(rf'<input type="date" name="{name}" value="{today}"', html), name
    assert selected(html, "comparator") == [str(comparator.pk)]
    assert selected(html, "thermometer") == [str(thermometer.pk)]
    assert selected(html, "configuration") == [str(lab_setup.pk)]
    # a second comparator: no longer the obvious one, nothing chosen for the technician
    a_comparator("PK-2", user=people["tech"])
    html = client.get(reverse("calibration:calibration-new")).content.decode()
    assert selected(html, "comparator") == [] and selected(html, "thermometer") == [str(thermometer.pk)]
    # an existing calibration's edit page keeps its own dates, not today's
    calibration = new_calibration(lab_setup, user=people["tech"], upload=False)
    edit = client.get(reverse("calibration:calibration-edit", args=[calibration.pk])).content.decode()
    assert calibration.calibrated_on != timezone.localdate()
    assert f'name="calibrated_on" value="{calibration.calibrated_on.isoformat()}"' in edit


def test_placeholders_are_hints_not_data_and_the_search_names_certificate_numbers(client, lab_setup, people):
    client.force_login(people["tech"])
    form = client.get(reverse("calibration:calibration-new")).content.decode()
    field = form[form.index('name="resolving_power"'):]
    field = form[form.rindex("<textarea", 0, form.index('name="resolving_power"')):form.index("</textarea>")]
    hint = re.search(r'placeholder="([^"]*)"', field).group(1)
    assert hint == "angle, radial, tangential: one line per field angle"  # no number that reads as data
    listing = client.get(reverse("calibration:calibrations")).content.decode()
    assert 'placeholder="Certificate number, camera serial, make, customer"' in listing
    verify = client.get(reverse("reports:verify-number")).content.decode()
    assert 'placeholder="as printed, e.g. CAL-2026-0001"' in verify  # an example, said so


def test_a_reduced_plate_folds_its_upload_box_under_its_result(client, lab_setup, people):
    calibration = new_calibration(lab_setup, user=people["tech"], upload=False)
    plate = calibration.plates.get()
    client.force_login(people["tech"])
    assert '<details class="card upload" open id="upload">' in client.get(plate.get_absolute_url()).content.decode()
    lab.rtables_upload(plate=plate, files=seed_files(), user=people["tech"])
    html = client.get(plate.get_absolute_url()).content.decode()
    assert '<details class="card upload" id="upload">' in html and "the plate is reduced: open to replace" in html


@pytest.fixture
def issued_long_ago(lab_setup, people):
    calibration = new_calibration(lab_setup, user=people["tech"])
    certificate = issue(calibration, people)
    first = calibration.plates.get().rtables.order_by("pk").first()
    return certificate, first


def test_a_revisions_copied_files_show_when_and_by_whom_they_were_first_uploaded(client, issued_long_ago, people):
    certificate, original = issued_long_ago
    revision = workflow.amendment_open(certificate=certificate, user=people["signatory"], reason="a typo in r")
    copy = revision.plates.get().rtables.get(diameter=original.diameter)
    assert copy.uploaded_at > original.uploaded_at and copy.stored_as == original.stored_as
    client.force_login(people["tech"])
    html = client.get(revision.plates.get().get_absolute_url()).content.decode()
    first = timezone.localtime(original.uploaded_at, datetime.UTC).strftime("%Y-%m-%d %H:%M")
    copied = timezone.localtime(copy.uploaded_at, datetime.UTC).strftime("%Y-%m-%d %H:%M")
    name = original.uploaded_by.get_full_name() or original.uploaded_by.username  # a name, as everywhere
    assert (f"{first} UTC by {name} <span class=\"small muted\">(copied into this "
            f"revision {copied})</span>") in html


def test_a_date_in_the_future_is_refused_and_nothing_is_saved(client, lab_setup, people):
    """An outside tester entered 9999-12-31 as the calibration date: accepted, and the equipment check then
    judged the equipment on a day that has not come."""
    calibration = new_calibration(lab_setup, user=people["tech"], upload=False)
    before = (calibration.received_on, calibration.calibrated_on)
    client.force_login(people["tech"])
    response = client.post(reverse("calibration:calibration-edit", args=[calibration.pk]), {
        "camera": calibration.camera_id, "configuration": calibration.configuration_id,
        "received_on": calibration.received_on or "", "calibrated_on": "9999-12-31", "temperature_c": "20.5"})
    assert response.status_code == 400
    assert "9999-12-31 is in the future" in response.content.decode()
    # a received date to come is said as such, not as "before the date received" (a second tester)
    response = client.post(reverse("calibration:calibration-edit", args=[calibration.pk]), {
        "camera": calibration.camera_id, "configuration": calibration.configuration_id,
        "received_on": "9999-12-30", "calibrated_on": calibration.calibrated_on or "", "temperature_c": "20.5"})
    assert response.status_code == 400 and "9999-12-30 is in the future" in response.content.decode()
    calibration.refresh_from_db()
    assert (calibration.received_on, calibration.calibrated_on) == before
    tomorrow = timezone.localdate() + datetime.timedelta(days=1)  # a lab east of UTC: its today is allowed
    response = client.post(reverse("calibration:calibration-edit", args=[calibration.pk]), {
        "camera": calibration.camera_id, "configuration": calibration.configuration_id,
        "calibrated_on": tomorrow.isoformat(), "temperature_c": "20.5"})
    assert response.status_code == 302


def test_a_revisions_draft_states_its_files_first_reception(issued_long_ago, people, tmp_path):
    certificate, original = issued_long_ago
    revision = workflow.amendment_open(certificate=certificate, user=people["signatory"], reason="a typo in r")
    path = tmp_path / "draft.pdf"
    path.write_bytes(drafts.draft_pdf(revision))
    text = " ".join(subprocess.run(["pdftotext", str(path), "-"], capture_output=True, check=True,
                                   text=True).stdout.split())
    first = timezone.localtime(original.uploaded_at, datetime.UTC).strftime("%Y-%m-%d %H:%M")
    name = original.uploaded_by.get_full_name() or original.uploaded_by.username
    assert f"SHA-256 {original.sha256}; uploaded {first} UTC by {name} (copied into this revision" in text
