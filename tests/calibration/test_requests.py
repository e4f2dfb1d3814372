"""Requests an attacker shapes (issue #23): NUL characters, a number that is not one, a token header that is
not a token, the verify limit under parallel requests, and what caches may keep of a signed-in user's pages."""

import threading

import pytest
from django.db import connection
from django.urls import reverse
from rest_framework.test import APIClient

from accounts.models import RateWindow
from accounts.throttling import count_hit
from calibration.models import Customer


@pytest.mark.parametrize("url", ["/verify/%00/", "/calibrations/?q=%00", "/customers/?q=a%00b",
                                 "/api/v1/customers/?q=%00", "/verify/?number=%00"])
def test_a_nul_in_the_path_or_the_query_is_400_never_500(client, people, url):
    client.force_login(people["tech"])
    response = client.get(url)
    assert response.status_code == 400, (url, response.status_code)
    assert "NUL character" in response.content.decode()


def test_a_nul_in_a_form_field_or_a_json_string_is_400_and_nothing_is_saved(client, people):
    client.force_login(people["tech"])
    response = client.post(reverse("calibration:customer-new"), {"name": "Aero\x00Survey"})
    assert response.status_code == 400 and "NUL character" in response.content.decode()
    api = APIClient()
    api.force_authenticate(people["tech"])
    response = api.post(reverse("api-customers"), {"name": "Aero\x00Survey", "address": ["x"]}, format="json")
    assert response.status_code == 400 and "NUL character" in response.json()["detail"]
    response = api.post(reverse("api-customers"), {"name": "Aero Survey", "contact": {"k\x00": 1}}, format="json")
    assert response.status_code == 400
    assert not Customer.objects.exists()


def test_a_number_with_a_slash_is_told_what_a_number_is(client):
    response = client.get(reverse("reports:verify-number"), {"number": "a/b"})
    assert response.status_code == 400
    assert "letters, digits and hyphens only" in response.content.decode()
    assert client.get(reverse("reports:verify-number"), {"number": "cal-2026-0001"}).url == \
        reverse("reports:verify", args=["CAL-2026-0001"])


def test_only_a_live_token_earns_the_larger_body_limit(client, people, settings):
    from accounts.tokens import new_token

    settings.MAX_ANONYMOUS_REQUEST_BYTES, settings.MAX_REQUEST_BYTES = 1000, 100_000
    body = b"{" + b" " * 5000 + b"}"
    for header in ("Token anything", "Token ", "Bearer x"):
        response = client.generic("POST", reverse("api-customers"), body, content_type="application/json",
                                  HTTP_AUTHORIZATION=header)
        assert response.status_code == 413, header
    _, key = new_token(people["tech"])
    response = client.generic("POST", reverse("api-customers"), body, content_type="application/json",
                              HTTP_AUTHORIZATION=f"Token {key}")
    assert response.status_code == 400  # read, and refused for what it says (no name), not for its size


def test_signed_in_pages_are_not_kept_by_caches_and_downloads_stay_private(client, issued, people):
    from accounts.tokens import new_token

    client.force_login(people["tech"])
    for url in (reverse("home"), reverse("calibration:calibrations"), issued.calibration.get_absolute_url()):
        assert client.get(url)["Cache-Control"] == "private, no-store", url
    pdf = client.get(reverse("reports:pdf", args=[issued.number]))
    assert pdf.status_code == 200 and pdf["Cache-Control"] == "private, no-store"  # downloads too (issue #29, 8)
    plate = issued.calibration.plates.first()
    rtable = plate.rtables.first()
    received = client.get(reverse("calibration:received-file", args=[plate.pk, "rtable", rtable.pk]))
    assert received.status_code == 200 and received["Cache-Control"] == "private, no-store"
    _, key = new_token(people["tech"])
    dcc = APIClient().get(f"/api/v1/certificates/{issued.number}/dcc", HTTP_AUTHORIZATION=f"Token {key}")
    assert dcc.status_code == 200 and "no-store" in dcc["Cache-Control"]
    client.force_login(people["tech"])
    from tests.factories import LAB_ADMIN, make_user

    client.force_login(make_user("labadmin", LAB_ADMIN))
    assert client.get(reverse("calibration:staff"))["Cache-Control"] == "private, no-store"
    assert client.get(reverse("audit:events-csv"))["Cache-Control"] == "private, no-store"
    client.logout()
    assert "Cache-Control" not in client.get(reverse("reports:verify-number")).headers


@pytest.mark.django_db(transaction=True)
def test_the_verify_limit_holds_under_parallel_requests():
    """40 requests at once, from one address: the counter gives each its own count, 1 to 40, so a limit
    of 20 lets exactly 20 through (the old cache.add/incr let 24 to 40 through)."""
    counts, errors = [], []
    start = threading.Barrier(40)

    def one():
        try:
            start.wait()
            counts.append(count_hit("verify:192.0.2.7", 60))
        except Exception as error:  # noqa: BLE001 - reported below
            errors.append(error)
        finally:
            connection.close()

    threads = [threading.Thread(target=one) for _ in range(40)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert sorted(counts) == list(range(1, 41))
    assert sum(count <= 20 for count in counts) == 20
    assert RateWindow.objects.get().count == 40


@pytest.mark.parametrize("text, reason", [
    ("0 x 0 mm", "Each side of the format is 10 to 500 mm"),
    ("230x230", "State the format as width x height in mm"),
    ("1e9 x 1e9 mm", "State the format as width x height in mm"),
])
def test_a_camera_format_is_width_by_height_in_mm_of_a_camera(client, people, text, reason):
    """A '0 x 0 mm' format made camera models with an RMS of 1e-17 px (issue #23)."""
    client.force_login(people["tech"])
    customer = Customer.objects.create(name="Aero Survey")
    response = client.post(reverse("calibration:camera-new"), {
        "customer": customer.pk, "make": "Wild", "model": "RC8", "serial": "1", "nominal_focal_length_mm": "152.4",
        "format": text})
    assert response.status_code == 400 and reason in response.content.decode()
    api = APIClient()
    api.force_authenticate(people["tech"])
    response = api.post(reverse("api-cameras"), {"customer": customer.pk, "make": "Wild", "model": "RC8",
                                                  "serial": "1", "nominal_focal_length_mm": "152.4",
                                                  "format": text}, format="json")
    assert response.status_code == 400 and reason in str(response.json()["format"])
    assert api.post(reverse("api-cameras"), {"customer": customer.pk, "make": "Wild", "model": "RC8",
                                             "serial": "1", "nominal_focal_length_mm": "152.4",
                                             "format": "230 x 230 mm"}, format="json").status_code == 201


def test_a_session_idle_for_half_an_hour_ends(client, people, settings):
    import time

    client.force_login(people["tech"])
    assert client.get(reverse("home")).status_code == 200
    session = client.session
    session["last_seen"] = int(time.time()) - settings.SESSION_IDLE_S - 5
    session.save()
    response = client.get(reverse("calibration:calibrations"), follow=True)
    assert response.redirect_chain[0][0].startswith(reverse("login"))
    assert "You were logged out after 30 minutes without activity" in response.content.decode()
    assert "_auth_user_id" not in client.session
    # a session used within the half hour goes on
    client.force_login(people["tech"])
    session = client.session
    session["last_seen"] = int(time.time()) - settings.SESSION_IDLE_S + 60
    session.save()
    assert client.get(reverse("calibration:calibrations")).status_code == 200


def test_staff_find_a_calibration_by_its_certificate_number(client, issued, people):
    """Issue #22, 6: "CAL-2026-0002" found nothing on the calibrations list, which had no certificate column."""
    client.force_login(people["tech"])
    page = client.get(reverse("calibration:calibrations"), {"q": issued.number.lower()}).content.decode()
    assert f'href="{issued.calibration.get_absolute_url()}"' in page
    assert f'<td data-label="Certificate">{issued.number}</td>' in page
    assert "None." not in client.get(reverse("calibration:calibrations"), {"q": issued.number}).content.decode()
    assert "None." in client.get(reverse("calibration:calibrations"), {"q": "CAL-1999-0001"}).content.decode()
    # as a person types it (#31, 12): a part of the number, with its revision, or the PDF's name
    for typed in (issued.number[-4:], issued.number[4:], f"{issued.number} rev 0", f"{issued.number}, rev. 0",
                  f"{issued.number}.pdf"):
        page = client.get(reverse("calibration:calibrations"), {"q": typed}).content.decode()
        assert f'href="{issued.calibration.get_absolute_url()}"' in page, typed
    for typed in ("rev 1", f"{issued.number} rev 1", f"{issued.number}-rev1.pdf"):  # no revision 1 yet
        assert "None." in client.get(reverse("calibration:calibrations"), {"q": typed}).content.decode(), typed


def test_plates_show_their_parameters_and_a_mixed_mean_says_so(client, lab_setup, people):
    """Issue #22, 4: a plate reduced again with other parameters was averaged silently."""
    from calibration import services as lab
    from tests.factories import new_calibration

    calibration = new_calibration(lab_setup, user=people["tech"], plates=("1A", "2B"))
    client.force_login(people["tech"])
    page = client.get(calibration.get_absolute_url()).content.decode()
    assert "<td>balanced, 20°</td>" in page and "this mean mixes them" not in page
    lab.plate_reduce(plate=calibration.plates.get(label="2B"), user=people["tech"], fit_min_deg=22.5,
                     cfl_criterion="balanced")
    page = client.get(calibration.get_absolute_url()).content.decode()
    assert "balanced, 22.5°" in page and "not the calibration's parameters" in page
    assert "the plates were reduced with different parameters: this mean mixes them" in page


def test_a_nul_refused_at_an_upload_answers_in_the_uploads_error_shape(people, plate):
    """schemathesis found it: an upload's 400 is documented as {"errors": [...]}."""
    api = APIClient()
    api.force_authenticate(people["tech"])
    response = api.post(reverse("api-plate-rtables", args=[plate.pk]), {"fit_min_deg": "\x00"}, format="multipart")
    assert response.status_code == 400
    assert response.json()["errors"][0]["message"].startswith("The request holds a NUL character")
