"""Amendments that correct (ISO/IEC 17025 7.8.8): an amendment of results opens a revision of the
calibration, a draft copy that the technician corrects and that is reviewed and signed again; its
certificate states what it amends, why, and what changed, while the earlier PDF stays as issued."""

import hashlib
import re
import subprocess

import pytest
from django.urls import reverse
from rest_framework.test import APIClient

from calibration import services as lab
from calibration.models import Calibration, Reduction
from calibration.selectors import active_rtables, certified_cfl_points
from common import storage
from reports import abilities, selectors, services
from reports.models import Certificate
from tests.factories import PASSWORD, accepted, new_calibration, seed_files
from tests.reports.test_certificate_pdf import empty_shares

REASON = "Plate 1A's r-table I-II was typed with r at I 30° 0.020 mm long; the comparator's printout corrects it."


def pdf_text(pdf: bytes, tmp_path) -> str:
    path = tmp_path / "amendment.pdf"
    path.write_bytes(pdf)
    return " ".join(subprocess.run(["pdftotext", str(path), "-"], capture_output=True, check=True,
                                   text=True).stdout.split())


def mistyped_files():
    """The seed's r-tables with one r of bank I at 30° typed 0.020 mm long (a wrong reading)."""
    good = seed_files()
    header, *rows = good[0].content.decode().splitlines()
    wrong = [f"{bank},{beta},{float(r) + 0.020:.4f}" if (bank, beta) == ("I", "30") else f"{bank},{beta},{r}"
             for bank, beta, r in (row.split(",") for row in rows)]
    assert wrong != rows  # the seed has the row this changes
    return [lab.UploadedFile("I-II.csv", ("\n".join([header, *wrong]) + "\n").encode()), good[1]]


@pytest.fixture
def wrongly_issued(lab_setup, people):
    """A certificate issued from a plate whose r-table I-II carries a mistyped r."""
    calibration = new_calibration(lab_setup, user=people["tech"], upload=False)
    lab.rtables_upload(plate=calibration.plates.get(), files=mistyped_files(), user=people["tech"])
    return services.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                      password=PASSWORD)


def opened(certificate, user):
    api = APIClient()
    api.force_authenticate(user)
    return api.post(reverse("api-amendments", args=[certificate.number]), {"reason": REASON}, format="json")


def test_the_api_opens_a_revision_that_copies_the_calibration_and_leaves_the_certificate(wrongly_issued, people):
    issued_bytes = bytes(wrongly_issued.pdf)
    response = opened(wrongly_issued, people["tech"])
    assert response.status_code == 201, response.content
    body = response.json()
    revision = Calibration.objects.get(pk=body["calibration"])
    original = wrongly_issued.calibration
    assert body == {"calibration": revision.pk, "revises": original.pk, "number": wrongly_issued.number,
                    "amends_revision": 0}
    assert (revision.revises, revision.amendment_reason, revision.status) == (original, REASON, "in_progress")
    for name in ("camera_id", "configuration_id", "calibrated_on", "temperature_c", "cfl_criterion", "fit_min_deg"):
        assert getattr(revision, name) == getattr(original, name), name
    old_plate, new_plate = original.plates.get(), revision.plates.get()
    assert (new_plate.label, new_plate.orientation_deg) == (old_plate.label, old_plate.orientation_deg)
    # the same files (bytes and digests), under new rows that keep who uploaded them
    assert ([(r.diameter, r.sha256, r.stored_as, r.uploaded_by) for r in active_rtables(new_plate)]
            == [(r.diameter, r.sha256, r.stored_as, r.uploaded_by) for r in active_rtables(old_plate)])
    assert new_plate.rtables.first().measurements.count() == old_plate.rtables.first().measurements.count()
    copy, made = new_plate.reductions.get(), old_plate.reductions.get()
    assert (copy.result, copy.cfl_mm, copy.created_by) == (made.result, made.cfl_mm, made.created_by)
    assert set(copy.rtables.all()) == set(active_rtables(new_plate))
    # the issued certificate and calibration are as they were
    wrongly_issued.refresh_from_db()
    original.refresh_from_db()
    assert wrongly_issued.superseded_at is None and original.status == Calibration.Status.ISSUED
    assert bytes(wrongly_issued.pdf) == issued_bytes
    assert hashlib.sha256(storage.read(wrongly_issued.stored_as, wrongly_issued.sha256)).hexdigest() == \
        wrongly_issued.sha256


def test_the_corrected_revision_is_reviewed_signed_and_states_what_changed(wrongly_issued, people, tmp_path):
    issued_bytes = bytes(wrongly_issued.pdf)
    old_cfl = wrongly_issued.certified.result["cfl_mm"]["value"]
    revision = Calibration.objects.get(pk=opened(wrongly_issued, people["tech"]).json()["calibration"])
    plate = revision.plates.get()
    reduction = lab.rtables_upload(plate=plate, files=seed_files()[:1], user=people["tech"])  # the right I-II
    assert reduction is not None and reduction.plate == plate
    amendment = services.certificate_issue(calibration=accepted(revision, people), user=people["signatory"],
                                           password=PASSWORD)
    wrongly_issued.refresh_from_db()
    assert (amendment.number, amendment.revision, amendment.amends) == (wrongly_issued.number, 1, wrongly_issued)
    assert amendment.calibration == revision and amendment.customer == wrongly_issued.customer
    assert wrongly_issued.superseded_at is not None and bytes(wrongly_issued.pdf) == issued_bytes
    revision.refresh_from_db()
    assert revision.status == Calibration.Status.ISSUED
    new_cfl = amendment.certified.result["cfl_mm"]["value"]
    assert abs(new_cfl - old_cfl) > 5e-5  # the correction moves the certified CFL
    text = pdf_text(bytes(amendment.pdf), tmp_path)
    assert f"Amendment 1 to certificate {wrongly_issued.number}" in text
    assert REASON in text
    # the CFL as the certificate prints it (0.001 mm), one digit more only where both would read alike, said
    # so; its change the difference of the printed figures, in µm, signed, with a true minus
    places = 4 if round(old_cfl, 3) == round(new_cfl, 3) else 3
    printed = round(new_cfl, places) - round(old_cfl, places)
    change = f"{printed * 1000:+.{places - 3}f}".replace("-", "−")
    lines = [" ".join(line.split()) for page in pdf_pages(bytes(amendment.pdf), tmp_path, layout=True)
             for line in page.splitlines()]
    assert f"CFL (mm){' *' if places == 4 else ''} {old_cfl:.{places}f} {new_cfl:.{places}f} {change} µm" in lines
    assert ("one digit more than elsewhere" in text) == any(re.match(r".+\) \* ", line) for line in lines)
    # (a hyphen at a line's end is taken for a soft one by pdftotext: "I-" + "II" may read "III")
    assert re.search(r"Files replaced: plate 1A r-table I-?II: I-II\.csv", text)
    assert "changes no result" not in text
    # the earlier certificate's calibration says what corrected it; the revision is not issued twice
    assert original_history(wrongly_issued.calibration)[-1].startswith(f"{wrongly_issued.number} amendment 1")
    with pytest.raises(services.WorkflowError, match="Only a calibration accepted in review can be issued"):
        services.certificate_issue(calibration=revision, user=people["signatory"], password=PASSWORD)


def test_an_amended_certificate_with_a_conformity_statement_holds_its_results_and_signature_on_page_1(
        wrongly_issued, people, tmp_path):
    """Issue #31, 3: the change table and the conformity statement pushed the results and the signature to
    page 2. Page 1 keeps them, with a line for each: what changed (the table on page 2) and the verdicts (the
    statement in section 4). A reason too long for page 1 is cut there and given in full on page 2."""
    reason = REASON + " " + "The printout of the comparator's run 17 is attached to the job file. " * 4
    revision = services.amendment_open(certificate=wrongly_issued, user=people["tech"], reason=reason)
    lab.rtables_upload(plate=revision.plates.get(), files=seed_files()[:1], user=people["tech"])
    lab.specification_record(calibration=revision, user=people["tech"], fields={
        "rule": "simple", "agreed_with": "Aero Survey, order 77", "cfl_min_mm": 150.0, "cfl_max_mm": 156.0,
        "distortion_max_um": 5.0, "ppa_offset_max_mm": 0.5})
    amendment = services.certificate_issue(calibration=accepted(revision, people), user=people["signatory"],
                                           password=PASSWORD)
    pages = [" ".join(page.split()) for page in pdf_pages(bytes(amendment.pdf), tmp_path)]
    first, second = pages[0], pages[1]
    cfl = amendment.certified.result["cfl_mm"]
    assert f"{cfl['value']:.3f} ± {cfl['expanded_uncertainty']:.3f} mm" in first
    assert "Signed by Signatory Tester, Signatory" in first
    was, now = wrongly_issued.certified.result["cfl_mm"]["value"], cfl["value"]
    places = 4 if round(was, 3) == round(now, 3) else 3  # the printed change: the printed figures' difference
    shown = f"{(round(now, places) - round(was, places)) * 1000:+.{places - 3}f}".replace("-", "−")
    assert (f"What changed: plate 1A r-table I-II replaced; CFL {shown} µm" in first
            and "; see page 2." in first)
    assert reason not in first and reason[:150] in first and "(in full on page 2)" in first
    assert "Conformity with the customer's specification: CFL conforms; Largest |distortion| does not conform; " \
           "PPA from the fiducial centre" in first
    assert "Statement of conformity" not in first and "Revision 0 This revision Change" not in first
    assert "Amendment 1: why and what changed" in second and reason in second
    assert "Revision 0 This revision Change" in second
    # the statement in full in section 4, its figures as the results state them
    body = " ".join(pages)
    section_4 = body[body.index("4. Results"):body.index("5. Statement of uncertainty")]
    assert "Statement of conformity" in section_4
    assert f"{cfl['value']:.3f} mm ± {cfl['expanded_uncertainty']:.3f}" in section_4
    # and the pages that follow page 1 are full (#31, 9)
    shares = empty_shares(bytes(amendment.pdf), tmp_path)
    assert max(shares[:-1]) <= 1 / 3, [f"{s:.0%}" for s in shares]


def pdf_pages(pdf: bytes, tmp_path, layout=False) -> list[str]:
    path = tmp_path / "pages.pdf"
    path.write_bytes(pdf)
    return subprocess.run(["pdftotext", *(["-layout"] if layout else []), str(path), "-"], capture_output=True,
                          check=True, text=True).stdout.split("\f")[:-1]


def original_history(calibration) -> list[str]:
    return [event.comment for event in calibration.workflow_events.order_by("created_at", "id")]


def test_a_revision_goes_through_readiness_and_review_again(wrongly_issued, people):
    revision = services.amendment_open(certificate=wrongly_issued, user=people["tech"], reason=REASON)
    # the copied reductions keep their makers: the technician who measured still cannot review it
    assert not abilities.review(people["tech"], revision)
    with pytest.raises(services.WorkflowError, match="Only a calibration accepted in review can be issued"):
        services.certificate_issue(calibration=revision, user=people["signatory"], password=PASSWORD)
    # a blocking item refuses its submission like any calibration's: here a repeated r-table
    header, *rows = mistyped_files()[0].content.decode().splitlines()  # the revision's own I-II
    banks = {"I": "III", "II": "IV"}
    copied = [header] + [banks[row.split(",")[0]] + row[row.index(","):] for row in rows]
    lab.rtables_upload(plate=revision.plates.get(), files=[lab.UploadedFile(
        "III-IV.csv", ("\n".join(copied) + "\n").encode())], user=people["tech"])
    with pytest.raises(services.WorkflowError, match="repeats diameter I-II"):
        services.calibration_submit(calibration=revision, user=people["tech"])


def test_one_correction_at_a_time_and_no_administrative_amendment_beside_it(wrongly_issued, people):
    first = services.amendment_open(certificate=wrongly_issued, user=people["tech"], reason=REASON)
    response = opened(wrongly_issued, people["signatory"])
    assert response.status_code == 409 and f"Calibration #{first.pk} already corrects" in response.json()["detail"]
    with pytest.raises(services.WorkflowError, match=f"Calibration #{first.pk} is correcting"):
        services.certificate_amend(certificate=wrongly_issued, user=people["signatory"], password=PASSWORD,
                                   reason="the customer's address")
    assert Calibration.objects.filter(revises=wrongly_issued.calibration).count() == 1


def test_a_revision_needs_its_reason_and_the_right_role(wrongly_issued, people):
    before = Calibration.objects.count()
    api = APIClient()
    api.force_authenticate(people["tech"])
    response = api.post(reverse("api-amendments", args=[wrongly_issued.number]), {"reason": "  "}, format="json")
    assert response.status_code == 400 and "reason" in response.json()
    with pytest.raises(services.WorkflowError, match="needs its reason"):
        services.amendment_open(certificate=wrongly_issued, user=people["tech"], reason=" ")
    with pytest.raises(services.WorkflowError, match="a technician or a signatory"):
        services.amendment_open(certificate=wrongly_issued, user=people["reviewer"], reason=REASON)
    assert Calibration.objects.count() == before
    assert api.post(reverse("api-amendments", args=["CAL-1999-0001"]), {"reason": REASON},
                    format="json").status_code == 404


def test_an_administrative_amendment_says_it_changes_no_result(issued, people, tmp_path):
    amendment = services.certificate_amend(certificate=issued, user=people["signatory"], password=PASSWORD,
                                           reason="The customer's address was misspelt.")
    text = pdf_text(bytes(amendment.pdf), tmp_path)
    assert "This amendment changes no result" in text and "Files replaced" not in text


def test_the_page_opens_a_revision_and_shows_it_on_both_calibrations(wrongly_issued, people, client):
    client.force_login(people["tech"])
    page = client.get(wrongly_issued.calibration.get_absolute_url()).content.decode()
    assert reverse("reports:revise", args=[wrongly_issued.number]) in page
    response = client.post(reverse("reports:revise", args=[wrongly_issued.number]), {"reason": REASON})
    revision = Calibration.objects.get(revises=wrongly_issued.calibration)
    assert response.status_code == 302 and response.url == revision.get_absolute_url() + "#workflow"
    page = client.get(revision.get_absolute_url()).content.decode()
    assert "A revision</strong> of" in page and f"{wrongly_issued.number} revision 1" in page
    page = client.get(wrongly_issued.calibration.get_absolute_url()).content.decode()
    assert f"Corrected by <a href=\"{revision.get_absolute_url()}\">calibration #{revision.pk}</a>" in page
    assert reverse("reports:revise", args=[wrongly_issued.number]) not in page  # one at a time
    # the draft of the revision previews as the amendment it will be
    preview = client.get(reverse("reports:preview", args=[revision.pk]))
    assert preview.status_code == 200 and preview["Content-Type"] == "application/pdf"
    assert Reduction.objects.filter(plate__calibration=revision).count() == 1
    assert Certificate.objects.count() == 1


@pytest.mark.parametrize("unit, was, now, expected", [
    # a CFL that moved 0.1 µm reads alike at 0.001 mm: one digit more, flagged; the change in µm
    ("mm", 153.28561, 153.28572, ("153.2856", "153.2857", "+0.1 µm", True)),
    # the change is the difference of the figures as printed: 153.291 -> 153.289 is −2 µm (a true minus)
    ("mm", 153.2910, 153.2886, ("153.291", "153.289", "−2 µm", False)),
    ("µm", -108.74, -108.92, ("−108.7", "−108.9", "−0.2 µm", False)),
    # an outside tester's row: 9.26 -> 9.14 printed 9.3 -> 9.1 read as a change of −0.2
    ("µm", 9.26, 9.14, ("9.3", "9.1", "−0.2 µm", False)),
    # and another's: moved −0.037 µm, yet printed 65.0 -> 64.9 on page 1: listed, as printed
    ("µm", 64.9512, 64.9142, ("65.0", "64.9", "−0.1 µm", False)),
    # U(CFL) in mm as Results print it: 0.005 -> 0.005 reads alike, one digit more
    ("mm", 0.00461, 0.00472, ("0.0046", "0.0047", "+0.1 µm", True)),
    ("", 1.80, 1.85, ("1.80", "1.85", "+0.05", False)),
    ("mm", None, 0.006, ("not stated", "0.006", "", False)),
])
def test_a_changed_figure_is_printed_in_the_certificates_digits(unit, was, now, expected):
    row = selectors.change_row("k", "label", unit, was, now)
    assert (row["old_text"], row["new_text"], row["change_text"], row["finer"]) == expected


def test_a_figure_that_moved_less_than_its_printed_change_is_not_listed():
    # an outside tester's CFL: 153.285584 -> 153.285636 reads 153.2856 twice: not listed, not "+0.1 µm"
    assert selectors.change_row("k", "CFL", "mm", 153.285584, 153.285636) is None
    assert selectors.change_row("k", "σ̂₀", "", 1.801, 1.804) is None


@pytest.mark.parametrize("seed", range(3))
def test_every_listed_change_is_the_difference_of_its_printed_figures(seed):
    """Whatever the figures, a row's arithmetic holds as read: printed new − printed old = printed change."""
    import numpy as np

    rng = np.random.default_rng(seed)
    for unit, scale in (("mm", 153.0), ("µm", 100.0), ("", 2.0)):
        for _ in range(500):
            was = scale * rng.uniform(-1, 1)
            now = was + rng.choice([1e-5, 1e-4, 1e-3, 1e-2, 0.1]) * rng.normal()
            row = selectors.change_row("k", "x", unit, was, now)
            if row is None:
                continue
            def value(text):
                return float(text.replace("−", "-"))
            old, new = value(row["old_text"]), value(row["new_text"])
            change = value(row["change_text"].split()[0].replace("+", ""))
            assert old != new
            assert change == pytest.approx((new - old) * (1000 if unit == "mm" else 1), abs=1e-9), row


def test_the_cameras_history_greys_a_superseded_calibration_and_draws_one_point_per_certificate(
        wrongly_issued, people, client):
    """#31, 10: the camera's history listed the corrected calibration as plain "Issued" and its trend drew the
    two calibrations of one certificate on top of each other."""
    revision = services.amendment_open(certificate=wrongly_issued, user=people["tech"], reason=REASON)
    lab.rtables_upload(plate=revision.plates.get(), files=seed_files()[:1], user=people["tech"])
    client.force_login(people["reviewer"])
    camera_url = revision.camera.get_absolute_url()
    before = client.get(camera_url).context["history"]
    assert [entry.superseded_by for entry in before] == ["", ""]  # the revision not issued yet: nothing yet
    amendment = services.certificate_issue(calibration=accepted(revision, people), user=people["signatory"],
                                           password=PASSWORD)
    response = client.get(camera_url)
    html = response.content.decode()
    history = {entry.calibration: entry for entry in response.context["history"]}
    assert history[wrongly_issued.calibration].superseded_by == "rev 1" and history[revision].superseded_by == ""
    url = wrongly_issued.calibration.get_absolute_url()
    assert f'<tr class="superseded-by-revision"><td><a href="{url}">' in html
    assert f'<tr><td><a href="{revision.get_absolute_url()}">' in html  # the revision's row as any
    assert '<td data-label="Status">superseded by rev 1</td>' in html
    points = certified_cfl_points(list(history.values()))
    assert [p.cfl_mm for p in points] == [amendment.certified.result["cfl_mm"]["value"]]
