"""The flows a technician follows, in a real browser against a live server."""

import re
from pathlib import Path

import pytest
from django.contrib.auth.models import User

from calibration.models import Plate, Reduction, RTable
from tests.factories import grant

SEED = Path(__file__).resolve().parents[2] / "calibration" / "demo" / "seed-plate-1A"


@pytest.fixture
def technician(transactional_db):
    user = User.objects.create_user("tech", password="calibrate-browser")
    return grant(user, "Technician", "Lab administrator")  # this technician also looks after the calibrators


def log_in(page, live_server):
    page.goto(f"{live_server.url}/")
    assert "/accounts/login/" in page.url
    page.fill("input[name=username]", "tech")
    page.fill("input[name=password]", "calibrate-browser")
    page.click("button[type=submit]")
    page.wait_for_selector("h1:has-text('Dashboard')")


def fill(page, fields: dict):
    for name, value in fields.items():
        field = page.locator(f"[name={name}]")  # a locator waits for the page the click opened
        if field.evaluate("e => e.tagName") == "SELECT":
            field.select_option(label=value)
        else:
            field.fill(value)


def test_a_calibration_from_login_to_figure_5(page, live_server, technician, tmp_path):
    log_in(page, live_server)

    page.click("nav >> text=Customers")
    page.click("text=New customer")
    fill(page, {"name": "Aero Survey", "contact": "ops@example.org"})
    page.click("button:has-text('Save')")
    page.wait_for_selector("h1:has-text('Aero Survey')")

    page.click("text=New camera")
    fill(page, {"make": "Wild", "model": "RC8", "serial": "4711", "nominal_focal_length_mm": "152.4"})
    page.click("button:has-text('Save')")
    page.wait_for_selector("h1:has-text('Wild RC8 s/n 4711')")

    page.click("nav >> text=Calibrators")
    page.click("text=New calibrator")
    fill(page, {"name": "Multicollimator", "serial": "MC-1"})
    page.click("button:has-text('Save')")
    page.set_input_files("input[name=file]", str(SEED / "calibrator.csv"))
    page.click("button:has-text('Add configuration')")
    page.wait_for_selector("text=Added a configuration from the calibrator file.")
    assert page.locator("td:has-text('44.968038')").count() == 1

    page.click("nav >> text=Cameras")
    page.click("text=4711")
    page.click("text=New calibration")
    page.select_option("[name=configuration]", index=1)
    fill(page, {"received_on": "2026-12-01", "calibrated_on": "2026-12-02", "temperature_c": "20.5"})
    page.click("button:has-text('Save')")
    page.wait_for_selector("h1:has-text('Calibration #')")

    fill(page, {"label": "1A", "orientation_deg": "0"})
    page.click("button:has-text('Add plate')")
    page.wait_for_selector("h1:has-text('Plate 1A')")

    # both r-tables in one go
    page.set_input_files("input[name=files]", [str(SEED / "I-II.csv"), str(SEED / "III-IV.csv")])
    page.click("button:has-text('Upload and reduce')")
    page.wait_for_selector("text=Stored 2 r-tables and reduced the plate.")
    assert page.locator("td.efl").first.inner_text() == "153.368"
    figure5 = page.locator("figure.figure5 svg").first
    assert figure5.is_visible()
    assert figure5.bounding_box()["width"] > 300
    assert page.locator("figure.figure3 svg").is_visible()
    assert Reduction.objects.filter(plate__label="1A").count() == 1

    # reduced, the result comes first: the upload box is folded (#31, 12) until one opens it
    assert not page.locator("button:has-text('Upload and reduce')").is_visible()
    page.click("#upload > summary")
    # the same files again (issue #22, 7): nothing stored, said so; back in the history, the picker is empty
    page.set_input_files("input[name=files]", [str(SEED / "I-II.csv"), str(SEED / "III-IV.csv")])
    assert page.locator("#chosen").inner_text() == "I-II.csv, III-IV.csv"
    page.click("button:has-text('Upload and reduce')")
    page.wait_for_selector("text=I-II.csv, III-IV.csv: already uploaded, nothing changed.")
    assert RTable.objects.count() == 2 and Reduction.objects.count() == 1
    page.go_back()
    page.wait_for_selector("h1:has-text('Plate 1A')")
    assert page.evaluate("document.getElementById('id_files').files.length") == 0
    assert page.locator("#chosen").inner_text() == ""
    page.go_forward()
    page.wait_for_selector("h1:has-text('Plate 1A')")

    # a broken file: its line is shown, nothing is saved
    broken = tmp_path / "I-II.csv"
    broken.write_text((SEED / "I-II.csv").read_text().replace("II,30,88.775", "II,30,eighty-eight"))
    page.click("#upload > summary")
    page.set_input_files("input[name=files]", str(broken))
    page.click("button:has-text('Upload and reduce')")
    page.wait_for_selector(".upload-errors")
    row = page.locator(".upload-errors tbody tr").first
    assert row.locator("td").nth(0).inner_text() == "I-II.csv"
    assert row.locator("td").nth(1).inner_text() == "11"
    assert "r_mm 'eighty-eight' is not a number" in row.locator("td").nth(2).inner_text()
    assert RTable.objects.count() == 2 and Reduction.objects.count() == 1
    # the error is where the eye is: focused, in view, announced
    assert page.evaluate("document.activeElement.classList.contains('form-errors')")
    assert page.locator(".form-errors").get_attribute("role") == "alert"
    assert page.locator(".form-errors").is_visible()

    # a refused reduction is told at its own form, in the words of the action, not as a file error
    page.fill("#reduce-again [name=fit_min_deg]", "44")
    page.click("button:has-text('Reduce again')")
    page.wait_for_selector("#reduce-again .form-errors")
    said = page.locator("#reduce-again .form-errors").inner_text()
    assert said.startswith("Not reduced again.") and ".csv" not in said
    assert page.evaluate("document.activeElement.closest('#reduce-again') !== null")
    box = page.locator("#reduce-again .form-errors").bounding_box()
    assert 0 <= box["y"] <= page.viewport_size["height"]  # in view, not 4,000 px down the page

    # reduced again with other parameters (issue #22, 4): the calibration page shows each plate's criterion
    # and fit angles, marks the one that is not the calibration's, and readiness asks for it to be redone
    page.fill("#reduce-again [name=fit_min_deg]", "15")
    page.click("button:has-text('Reduce again')")
    page.wait_for_selector("text=Reduced the plate again; the earlier reductions are kept.")
    page.click("nav.breadcrumbs >> text=Calibration #")
    marked = page.locator("td.warning[title^='not the calibration']")
    assert marked.inner_text() == "balanced, 15°"
    assert "reduced with fit angles from 15°" in page.locator("#readiness").inner_text()
    page.go_back()
    page.fill("#reduce-again [name=fit_min_deg]", "20")
    page.click("button:has-text('Reduce again')")
    page.wait_for_selector("text=Reduced the plate again; the earlier reductions are kept.")

    # every plate reduced: the readiness list at the top of the calibration page says what still blocks it
    # (one plate of the seed: its model check fails), and submitting is refused with that reason
    page.click("nav.breadcrumbs >> text=Calibration #")
    readiness = page.locator("#readiness")
    assert "The model check failed" in readiness.inner_text() and "one orientation" in readiness.inner_text()
    assert readiness.bounding_box()["y"] < page.locator("#certified").bounding_box()["y"]
    assert page.locator("button:has-text('Submit for review')").is_disabled()  # still in the technician's hands
    assert re.match(r"\d+ items? blocks? submission", page.locator("#submit-blocked").inner_text())


def test_drag_and_drop_fills_the_file_picker(page, live_server, technician, configuration_plate):
    log_in(page, live_server)
    page.goto(f"{live_server.url}{configuration_plate.get_absolute_url()}")
    contents = [(name, (SEED / name).read_text()) for name in ("I-II.csv", "III-IV.csv")]
    page.evaluate("""(files) => {
        const transfer = new DataTransfer();
        for (const [name, text] of files) transfer.items.add(new File([text], name, {type: "text/csv"}));
        const zone = document.getElementById("dropzone");
        zone.dispatchEvent(new DragEvent("drop", {dataTransfer: transfer, bubbles: true, cancelable: true}));
    }""", contents)
    assert page.locator("#chosen").inner_text() == "I-II.csv, III-IV.csv"
    page.click("button:has-text('Upload and reduce')")
    page.wait_for_selector("text=Stored 2 r-tables and reduced the plate.")
    assert page.locator("td.efl").nth(1).inner_text() == "153.359"


@pytest.fixture
def configuration_plate(transactional_db, technician):
    import datetime

    from calibration import services
    from calibration.models import Calibration, Camera, Customer
    from equipment.models import Calibrator

    calibrator = Calibrator.objects.create(name="Seed calibrator", serial="SEED-B")
    configuration = services.calibrator_configuration_create(
        calibrator=calibrator, file=services.UploadedFile("calibrator.csv", (SEED / "calibrator.csv").read_bytes()))
    camera = Camera.objects.create(customer=Customer.objects.create(name="C"), make="M", model="N", serial="1",
                                   nominal_focal_length_mm="152.4")
    calibration = Calibration.objects.create(camera=camera, configuration=configuration,
                                             calibrated_on=datetime.date(2026, 12, 3))
    return Plate.objects.create(calibration=calibration, label="1A")


def test_an_invited_colleague_opens_the_mailed_link_and_chooses_a_password(page, live_server, technician):
    """The link's token rides in its fragment; the page's script posts it (issue #23), and takes it out of
    the address bar."""
    from tests.factories import invitation_link

    log_in(page, live_server)
    page.goto(f"{live_server.url}/staff/")
    fill(page, {"username": "newrev", "email": "newrev@example.org", "first_name": "New", "last_name": "Reviewer"})
    invite = page.locator("form:has(button:has-text('Invite'))")
    invite.locator("input[name=roles][value=Reviewer]").check()
    invite.locator("button:has-text('Invite')").click()
    page.wait_for_selector("text=mailed to newrev@example.org")
    link = invitation_link("newrev@example.org").replace("http://testserver", live_server.url)
    page.context.clear_cookies()
    page.goto(link)
    assert page.input_value("#id_token") == link.split("#", 1)[1] and "#" not in page.url
    page.click("button:has-text('Continue')")
    page.wait_for_selector("h1:has-text('Choose your password')")
    page.fill("#id_new_password1", "plates-and-collimators-42")
    page.fill("#id_new_password2", "plates-and-collimators-42")
    page.click("button:has-text('Set my password')")
    page.wait_for_selector("text=Your password is set. Log in with it.")
    assert User.objects.get(username="newrev").check_password("plates-and-collimators-42")
