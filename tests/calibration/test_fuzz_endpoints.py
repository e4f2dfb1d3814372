"""Random and malformed files and form values at the upload, edit and API endpoints.

Every answer is a form error (400), another 4xx with an error document, or a
redirect / created (a request that happened to be valid); never a 500. A
rejected request leaves the database exactly as it was.
"""

import json

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.test import Client
from django.urls import reverse
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from calibration.models import Calibration, Customer
from tests.conftest import lab_row_counts
from tests.factories import grant, once, rolled_back

text = st.one_of(st.text(max_size=40), st.sampled_from(["", " ", "nan", "-1", "1e999", "0", "20", "balanced",
                                                        "least-squares", "2026-13-45", "x" * 300, "\x00"]))
csv_like = st.one_of(
    st.binary(max_size=400),
    st.lists(st.lists(text, max_size=4).map(",".join), max_size=8).map(lambda rows: "\n".join(rows).encode(
        "utf-8", "surrogatepass")),
    st.binary(max_size=200).map(lambda b: b"PK\x03\x04" + b),
)
file_name = st.sampled_from(["I-II.csv", "a.xlsx", "no-extension", "r é ü.csv", "x" * 300 + ".csv", ".csv"])


def snapshot():
    return (lab_row_counts(),
            list(Customer.objects.order_by("pk").values_list("name", "address", "contact")),
            list(Calibration.objects.order_by("pk").values_list("temperature_c", "notes", "status")))


@st.composite
def request_case(draw, plate, calibration, customer, calibrator):
    kind = draw(st.sampled_from(["upload", "api-upload", "customer-edit", "camera-new", "calibration-new",
                                 "api-calibration", "configuration", "plate-new", "reduce"]))
    files = [SimpleUploadedFile(draw(file_name), draw(csv_like)) for _ in range(draw(st.integers(0, 3)))]
    values = {key: draw(text) for key in draw(st.lists(st.sampled_from(
        ["fit_min_deg", "cfl_criterion", "name", "address", "contact", "make", "model", "serial", "customer",
         "nominal_focal_length_mm", "camera", "configuration", "received_on", "calibrated_on", "temperature_c",
         "label", "orientation_deg", "calibrator", "notes"]), max_size=6, unique=True))}
    if kind == "upload":
        return "post", reverse("calibration:plate-upload", args=[plate.pk]), {**values, "files": files, **once()}
    if kind == "api-upload":
        return "api", reverse("api-plate-rtables", args=[plate.pk]), {**values, "files": files}
    if kind == "customer-edit":
        return "post", reverse("calibration:customer-edit", args=[customer.pk]), values
    if kind == "camera-new":
        return "post", reverse("calibration:camera-new"), values
    if kind == "calibration-new":
        return "post", reverse("calibration:calibration-new"), values
    if kind == "api-calibration":
        return "json", reverse("api-calibrations"), values
    if kind == "configuration":
        return "post", reverse("calibration:configuration-new", args=[calibrator.pk]), {**values, "file": files[:1]}
    if kind == "plate-new":
        return "post", reverse("calibration:plate-new", args=[calibration.pk]), values
    return "post", reverse("calibration:plate-reduce", args=[plate.pk]), values


@pytest.fixture
def targets(plate, seed_files, technician):
    from calibration import services

    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    calibration = plate.calibration
    return plate, calibration, calibration.camera.customer, calibration.configuration.calibrator


# The fixtures build the world once per test function; each example then runs in a savepoint of its own,
# rolled back at its end, with a client of its own: examples share nothing but that world, so the
# function-scoped fixtures hypothesis warns about are sound here (the health check is told so).
@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_random_requests_never_crash_and_rejected_ones_change_nothing(technician, targets, data):
    with rolled_back():
        one_example(technician, targets, data)


def one_example(technician, targets, data):
    client = Client()
    client.force_login(grant(technician, "Lab administrator"))
    how, url, payload = data.draw(request_case(*targets))
    before = snapshot()
    if how == "json":
        response = client.post(url, json.dumps(payload), content_type="application/json")
    else:
        response = client.post(url, payload)
    assert response.status_code < 500
    assert response.status_code in (201, 302, 400, 404, 409), (url, response.status_code)
    if response.status_code >= 400:
        assert snapshot() == before, url
        if how in ("api", "json"):
            assert isinstance(response.json(), dict) and response.json()
        else:
            html = response.content.decode()
            assert ('class="error"' in html or "upload-errors" in html or "errorlist" in html
                    or 'class="form-errors" role="alert"' in html), url
