"""The demo draft calibration through review (sent back once, then accepted) and issue in the browser, then
the customer's download and the QR code's link on a phone."""

from django.core.management import call_command

from reports.models import Certificate


def log_in(page, live_server, username):
    page.goto(f"{live_server.url}/accounts/login/")
    page.fill("input[name=username]", username)
    page.fill("input[name=password]", "calibrate")
    page.click("button[type=submit]")
    page.wait_for_load_state()


def log_out(page):
    page.click("button:has-text('Log out')")


def in_view(page, locator) -> bool:
    """The element lies wholly inside the window as the page now shows it (issue #22, 3)."""
    box, height = locator.bounding_box(), page.viewport_size["height"]
    return box is not None and 0 <= box["y"] and box["y"] + box["height"] <= height


def test_review_issue_and_download_as_the_demo_customer(page, live_server, transactional_db):
    call_command("load_demo", verbosity=0)
    log_in(page, live_server, "tech")
    page.click("nav >> text=Calibrations")
    page.locator("tr:has-text('In progress') a").first.click()
    draft_url = page.url
    # the readiness list stands at the top of the page: the seed's model check failed, nobody has decided
    readiness = page.locator("#readiness")
    assert readiness.bounding_box()["y"] < page.locator("#certified").bounding_box()["y"]
    assert "The model check failed" in readiness.inner_text()
    # Submit stays disabled while an item blocks it, and says how many (#31, 11)
    assert readiness.inner_text().startswith("Not ready: 1 item blocks submission.")
    assert page.locator("#submit-form button").is_disabled()
    assert page.locator("#submit-blocked").inner_text() == "1 item blocks submission (above)"
    # a plate label already taken: the error at its field, scrolled into view at the bottom of the page
    page.fill("#id_label", "1A")
    page.click("button:has-text('Add plate')")
    field_error = page.locator("ul.errorlist").first
    field_error.wait_for()
    assert in_view(page, field_error), field_error.bounding_box()
    log_out(page)

    # a reviewer records the cause and the decision; then the list is clear and the technician submits
    log_in(page, live_server, "reviewer")
    page.goto(draft_url)
    page.fill("#decision-cause", "The diameters differ beyond the 2-theta term, on both plates.")
    page.select_option("#decision-choice", "issue_scaled")
    page.click("button:has-text('Record the decision')")
    page.wait_for_selector("text=Recorded: Issue with the Birge-scaled uncertainty.")
    ready = page.locator("#readiness .notice")
    assert ready.inner_text().startswith("Ready:") and "ok" in ready.get_attribute("class").split()  # green
    log_out(page)
    log_in(page, live_server, "tech")
    page.goto(draft_url)
    page.click("button:has-text('Submit for review')")
    page.wait_for_selector("text=Submitted for review.")
    log_out(page)

    # the reviewer finds it in their queue and sends it back; the comment reaches the technician's dashboard
    log_in(page, live_server, "reviewer")
    page.click("nav >> text=Dashboard")
    link = draft_url.removeprefix(live_server.url)
    page.locator(f"section:has(h2:has-text('Awaiting your review')) a[href='{link}']").first.click()
    page.fill("textarea[name=comment]", "Plate 2B: check the r-table of III-IV.")
    page.click("button:has-text('Send back')")
    page.wait_for_selector("text=Sent back.")
    log_out(page)
    log_in(page, live_server, "tech")
    page.click("nav >> text=Dashboard")
    sent_back = page.locator("section:has(h2:has-text('Sent back to you'))")
    assert "Plate 2B: check the r-table of III-IV." in sent_back.inner_text()
    sent_back.locator("a").first.click()
    page.click("button:has-text('Submit for review')")
    page.wait_for_selector("text=Submitted for review.")
    log_out(page)

    log_in(page, live_server, "reviewer")
    page.goto(draft_url)
    page.fill("textarea[name=comment]", "Tables 5 and 8 checked.")
    page.click("button:has-text('Accept')")
    page.wait_for_selector("text=Accepted; a signatory may issue it.")
    log_out(page)

    log_in(page, live_server, "signatory")
    page.goto(draft_url)
    page.fill("input[name=password]", "not my password")
    page.click("button:has-text('Issue certificate')")
    wrong = page.locator("#workflow .workflow-message.error")
    wrong.wait_for()
    assert "password is not right" in wrong.inner_text() and in_view(page, wrong)
    page.fill("input[name=password]", "calibrate")
    before = Certificate.objects.count()
    # what the button says and whether it is disabled just after the press, kept across the navigation
    page.evaluate("""() => document.querySelector("form[data-busy]").addEventListener("submit", (event) => {
        setTimeout(() => {
            const button = event.target.querySelector("button");
            sessionStorage.setItem("busy", button.textContent + "|" + button.disabled);
        }, 10);
    })""")
    page.dblclick("button:has-text('Issue certificate')")  # pressed twice: one certificate
    page.wait_for_selector("text=Issued certificate CAL-", timeout=60_000)  # a loaded CI machine is slow
    assert page.evaluate("sessionStorage.getItem('busy')") == "Signing and issuing…|true"
    assert Certificate.objects.count() == before + 1
    certificate = Certificate.objects.order_by("-id").first()
    assert certificate.number.endswith("-0002")  # the demo's first certificate is -0001
    log_out(page)

    log_in(page, live_server, "customer")
    page.wait_for_selector("h1:has-text('your cameras')")
    page.click("text=Demo Optics Survey 6")
    page.wait_for_url("**/portal/cameras/*/")  # the click navigates: count on the camera's page
    assert page.locator("a:has-text('Download PDF')").count() == 2
    with page.expect_download() as download_info:
        page.locator(f"tr:has-text('{certificate.number}') a:has-text('Download PDF')").click()
    path = download_info.value.path()
    assert open(path, "rb").read() == bytes(certificate.pdf)

    # the QR code's link on a phone: the verdict first, green, and nothing wider than the screen
    phone = page.context.browser.new_context(viewport={"width": 390, "height": 844}).new_page()
    phone.goto(f"{live_server.url}/verify/{certificate.number}/?key={certificate.verification_key}")
    verdict = phone.locator("#verdict")
    assert verdict.inner_text().startswith("Genuine and current.")
    box = verdict.bounding_box()
    assert box["y"] < 300 and box["x"] >= 0 and box["x"] + box["width"] <= 390
    green = phone.evaluate("getComputedStyle(document.querySelector('#verdict')).backgroundColor")
    assert green == "rgb(231, 244, 234)"
    assert phone.evaluate("document.documentElement.scrollWidth") <= 390
    # the downloaded PDF checked there (#21): its signature, its signer, the revision; the SHA-256 wraps
    phone.set_input_files("#id_pdf", path)
    phone.click("button:has-text('Check')")
    verdict = phone.locator("#verdict")
    text = verdict.inner_text()
    assert text.startswith("Genuine.") and "Signature: intact, trusted" in text, text
    assert f"revision 0 of {certificate.number}" in text and "Camera Calibration Laboratory" in text
    assert phone.evaluate("document.documentElement.scrollWidth") <= 390
    assert phone.evaluate("[...document.querySelectorAll('#verdict li')].every(li => li.scrollWidth <= "
                          "li.clientWidth)")
    phone.context.close()


def test_the_auditor_follows_an_event_to_its_record_and_its_timeline(page, live_server, transactional_db):
    """Issue #22, 11: objects in the log were not links; timelines left out the fiducial files."""
    call_command("load_demo", verbosity=0)
    certificate = Certificate.objects.get()
    log_in(page, live_server, "auditor")
    page.goto(f"{live_server.url}/audit/?object_type=reports.certificate&object_id={certificate.pk}")
    link = page.locator(f"td a:has-text('certificate {certificate.number}')").first  # by its name (#31, 8)
    link.click()
    page.wait_for_selector("h1")
    assert f"/audit/certificate/{certificate.pk}/" in page.url  # the certificate's timeline
    assert "Certificate issued" in page.locator("main").inner_text()
    page.goto(f"{live_server.url}/audit/calibration/{certificate.calibration_id}/")
    assert "Fiducial file" in page.locator("main").inner_text()  # the fiducial uploads are in the timeline
    page.goto(f"{live_server.url}/audit/")
    page.locator("td a[title^='calibration.calibration ']").first.click()
    page.wait_for_selector("h1:has-text('Calibration #')")
