"""The JSON API: the whole flow of a calibration, and the error document of a bad file."""

import pytest
from django.contrib.auth.models import Group, User
from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse
from rest_framework.test import APIClient

from calibration.models import Measurement, Reduction, RTable
from equipment.models import Calibrator, CalibratorConfiguration
from tests.conftest import lab_row_counts as counts
from tests.factories import PASSWORD, grant


@pytest.fixture
def api(technician):
    client = APIClient()
    response = client.post(reverse("api-token"), {"username": "tech", "password": PASSWORD}, format="json")
    assert response.status_code == 200
    client.credentials(HTTP_AUTHORIZATION=f"Token {response.json()['token']}")
    return client


def csv_file(name, content):
    return SimpleUploadedFile(name, content if isinstance(content, bytes) else content.encode(), "text/csv")


def test_token_needs_the_right_password(technician):
    from audit.models import AuditEvent

    response = APIClient().post(reverse("api-token"), {"username": "tech", "password": "wrong"}, format="json")
    assert response.status_code == 400
    assert "token" not in response.json()
    response = APIClient().post(reverse("api-token"), {"username": "tech", "password": PASSWORD})
    assert response.status_code == 200 and response.json()["token"]
    logged = list(AuditEvent.objects.order_by("id").values_list("kind", "username"))
    assert logged[-2:] == [("login_failed", "tech"), ("login", "tech")]


def test_the_api_is_for_staff(db):
    assert APIClient().get(reverse("api-customers")).status_code == 401
    customer = User.objects.create_user("client", password="pw-client-1")
    customer.groups.add(Group.objects.get_or_create(name="Customer")[0])
    client = APIClient()
    client.force_authenticate(customer)
    assert client.get(reverse("api-customers")).status_code == 403


def test_the_whole_flow_through_the_api(api, seed_dir, technician):
    grant(technician, "Lab administrator")  # creates the calibrator too
    customer = api.post(reverse("api-customers"), {"name": "Aero", "address": "Field 1", "contact": "x@y"},
                        format="json").json()
    camera = api.post(reverse("api-cameras"), {
        "customer": customer["id"], "make": "Wild", "model": "RC8", "serial": "4711",
        "nominal_focal_length_mm": "152.4",
    }, format="json").json()
    response = api.post(reverse("api-calibrators"), {
        "name": "Multicollimator", "serial": "MC-7",
        "file": csv_file("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()),
    }, format="multipart")
    assert response.status_code == 201, response.content
    calibrator = response.json()
    assert len(calibrator["collimators"]) == 24 and calibrator["configuration"]
    response = api.post(reverse("api-calibrations"), {
        "camera": camera["id"], "calibrator": calibrator["id"], "received_on": "2026-12-01",
        "calibrated_on": "2026-12-02", "temperature_c": 20.5,
    }, format="json")
    assert response.status_code == 201, response.content
    calibration = response.json()
    assert calibration["configuration"] == calibrator["configuration"]
    plate = api.post(reverse("api-plates", args=[calibration["id"]]), {"label": "1A", "orientation_deg": 0},
                     format="json").json()
    assert api.get(reverse("api-plate-reduction", args=[plate["id"]])).status_code == 404

    response = api.post(reverse("api-plate-rtables", args=[plate["id"]]), {
        "files": [csv_file("I-II.csv", (seed_dir / "I-II.csv").read_bytes()),
                  csv_file("III-IV.csv", (seed_dir / "III-IV.csv").read_bytes())],
    }, format="multipart")
    assert response.status_code == 201, response.content
    doc = response.json()
    assert doc["diameters"][0]["efl_mm"] == pytest.approx(153.368, abs=5e-4)
    assert doc["cfl_mm"] == pytest.approx(153.292, abs=5e-4)
    assert doc["parameters"]["cfl_criterion"] == "balanced" and len(doc["parameters"]["rtables"]) == 2

    latest = api.get(reverse("api-plate-reduction", args=[plate["id"]])).json()
    assert latest["id"] == doc["id"] and latest["tipping"] == doc["tipping"]
    assert {"id", "created_at", "parameters", "efl_mm", "cfl_mm", "point_of_symmetry_mm"} <= set(latest)

    for name, pk in (("api-customer", customer["id"]), ("api-camera", camera["id"]),
                     ("api-calibrator", calibrator["id"]), ("api-calibration", calibration["id"]),
                     ("api-plate", plate["id"])):
        assert api.get(reverse(name, args=[pk])).status_code == 200, name
    listing = api.get(reverse("api-plates", args=[calibration["id"]])).json()
    assert [p["label"] for p in listing["results"]] == ["1A"]


def test_a_bad_file_gets_the_error_document_and_nothing_is_saved(api, plate, seed_dir):
    before = (RTable.objects.count(), Measurement.objects.count(), Reduction.objects.count())
    bad = (seed_dir / "I-II.csv").read_text().replace("I,7.5,20.168", "I,7.5,abc")
    response = api.post(reverse("api-plate-rtables", args=[plate.pk]), {
        "files": [csv_file("I-II.csv", bad), csv_file("III-IV.csv", (seed_dir / "III-IV.csv").read_bytes())],
    }, format="multipart")
    assert response.status_code == 400
    assert response.json() == {"errors": [{"file": "I-II.csv", "line": 7, "message": "r_mm 'abc' is not a number"}]}
    assert (RTable.objects.count(), Measurement.objects.count(), Reduction.objects.count()) == before


def test_a_bad_calibrator_file_gets_the_error_document_and_no_calibrator(api, technician):
    grant(technician, "Lab administrator")
    response = api.post(reverse("api-calibrators"), {
        "name": "Broken", "serial": "B-1", "file": csv_file("cal.csv", "bank,azimuth_deg\nI,135\n"),
    }, format="multipart")
    assert response.status_code == 400
    assert response.json()["errors"][0] == {
        "file": "cal.csv", "line": 1, "message": "missing column 'beta_nominal_deg'; "
                                                 "expected bank,azimuth_deg,beta_nominal_deg,beta_deg"}
    assert not Calibrator.objects.filter(serial="B-1").exists()
    assert CalibratorConfiguration.objects.count() == 0


def test_one_rtable_is_stored_and_the_reduction_waits(api, plate, seed_dir):
    response = api.post(reverse("api-plate-rtables", args=[plate.pk]),
                        {"files": [csv_file("I-II.csv", (seed_dir / "I-II.csv").read_bytes())]}, format="multipart")
    assert response.status_code == 201
    assert response.json()["reduction"] is None
    assert [r["diameter"] for r in response.json()["rtables"]] == ["I-II"]


def test_the_fiducial_file_goes_with_the_rtables(api, plate, seed_dir):
    from tests.factories import fiducial_file

    fiducials = fiducial_file("1A")
    response = api.post(reverse("api-plate-rtables", args=[plate.pk]), {"files": [
        csv_file("I-II.csv", (seed_dir / "I-II.csv").read_bytes()),
        csv_file("III-IV.csv", (seed_dir / "III-IV.csv").read_bytes()),
        csv_file(fiducials.name, fiducials.content)]}, format="multipart")
    assert response.status_code == 201
    body = response.json()
    assert body["fiducials"]["file_name"] == "1A-fiducials.csv" and len(body["rtables"]) == 2
    assert body["cfl_mm"] == pytest.approx(153.292, abs=5e-4)
    certified = api.get(reverse("api-calibration-certified", args=[plate.calibration_id])).json()
    symmetry = certified["fiducials"]["point_of_symmetry_mm"]
    # one plate: the PPA is not determined; the point of symmetry is given in the fiducial frame, where the
    # demo's files put it with two plates, (+0.004, -0.003) mm (one plate's tip takes the camera's deviation
    # too: within the 10 um of their U)
    assert certified["fiducials"]["ppa_mm"] is None and not certified["fiducials"]["ppa_determined"]
    assert abs(symmetry["x"]["value"] - 0.004) < 0.01 and symmetry["x"]["expanded_uncertainty"] > 0
    bad = api.post(reverse("api-plate-rtables", args=[plate.pk]), {"files": [
        csv_file("f.csv", b"point,x_mm,y_mm\nA,100,0\nB,-100,0\nC,0,100\nD,100,-500\n")]}, format="multipart")
    assert bad.status_code == 400
    assert bad.json()["errors"][0]["file"] == "f.csv" and bad.json()["errors"][0]["line"] == 5
    assert "lines A-B and C-D cross at" in bad.json()["errors"][0]["message"]


def test_bad_values_are_400_with_field_errors(api, plate):
    response = api.post(reverse("api-plate-rtables", args=[plate.pk]), {"fit_min_deg": "x"}, format="multipart")
    assert response.status_code == 400  # the uploads' documented shape, one entry per field
    assert {e["file"] for e in response.json()["errors"]} == {"files", "fit_min_deg"}
    response = api.post(reverse("api-plates", args=[plate.calibration.pk]), {"label": "1A"}, format="json")
    assert response.status_code == 400 and "already has a plate 1A" in response.json()["label"][0]
    response = api.post(reverse("api-cameras"), {"customer": 999, "make": "x"}, format="json")
    assert response.status_code == 400


def test_openapi_schema_and_docs_are_served_without_a_cdn(api):
    schema = api.get(reverse("api-schema"), HTTP_ACCEPT="application/vnd.oai.openapi+json")
    assert schema.status_code == 200
    assert "/api/v1/plates/{id}/rtables/" in schema.content.decode()
    client = APIClient()
    client.force_authenticate(User.objects.get(username="tech"))
    docs = client.get(reverse("api-docs"))
    html = docs.content.decode()
    assert docs.status_code == 200
    assert "/static/drf_spectacular_sidecar/swagger-ui-dist/swagger-ui-bundle.js" in html
    assert "cdn" not in html.lower() and "https://" not in html


def test_tokens_expire_are_revoked_and_end_with_a_password_change(client, settings, db):
    import datetime

    from django.contrib.auth.models import Group, User

    from accounts.models import ApiToken
    from accounts.tokens import digest_of

    user = User.objects.create_user("tokentech", password="long-enough-pass-1")
    user.groups.add(Group.objects.get_or_create(name="Technician")[0])
    api = APIClient()

    def token():
        response = api.post(reverse("api-token"), {"username": "tokentech", "password": "long-enough-pass-1"})
        assert response.status_code == 200 and "expires_at" in response.json()
        return response.json()["token"]

    def status_with(key):
        return APIClient(HTTP_AUTHORIZATION=f"Token {key}").get(reverse("api-cameras")).status_code

    key = token()
    assert status_with(key) == 200
    # only the key's keyed digest is stored: a copy of the database holds no usable token
    stored = ApiToken.objects.get(user=user)
    assert stored.digest == digest_of(key) and key not in str(list(ApiToken.objects.values()))
    assert status_with(stored.digest) == 401
    # an insider with the database but not the server's secret plants a row for a key of their choosing:
    # its plain SHA-256 authenticates nothing (issue #29, 6)
    import hashlib

    planted = "a-key-the-insider-chose-0123456789abcdef"
    ApiToken.objects.create(user=user, digest=hashlib.sha256(planted.encode()).hexdigest(), prefix=planted[:8])
    assert status_with(planted) == 401
    # ... or moves a token of their own to another account: the key names its account (an outside tester's)
    other = User.objects.create_user("tokenreviewer", password="long-enough-pass-2")
    own = token()
    ApiToken.objects.filter(digest=digest_of(own)).update(user=other)
    assert status_with(own) == 401
    assert status_with(f"{other.pk}.{own.partition('.')[2]}") == 401
    ApiToken.objects.filter(user=other).delete()
    ApiToken.objects.filter(pk=stored.pk).update(created_at=stored.created_at - datetime.timedelta(
        seconds=settings.API_TOKEN_TTL_S + 1))
    assert status_with(key) == 401  # expired
    assert token() != key  # a new one

    # one token per device: a second leaves the first working, and revoking one leaves the other
    key, other = token(), token()
    assert key != other and status_with(key) == status_with(other) == 200
    revoker = APIClient(HTTP_AUTHORIZATION=f"Token {key}")
    assert revoker.delete(reverse("api-token")).status_code == 204
    assert status_with(key) == 401 and status_with(other) == 200

    key = token()
    user.set_password("another-long-pass-2")
    user.save()
    assert status_with(key) == 401
    assert APIClient().delete(reverse("api-token")).status_code == 401


def test_every_error_under_the_api_is_json(api, client, settings):
    settings.DEBUG = True  # the make run configuration, where Django would answer its HTML debug page
    for url in ("/api/v1/plates/not-a-number/", "/api/v1/nothing-here/", "/api/v1/plates/999999/"):
        response = api.get(url)
        assert response.status_code == 404 and response["Content-Type"] == "application/json", url
        assert "detail" in response.json()
    assert api.delete(reverse("api-cameras")).json()["detail"]  # 405
    schema = api.get(reverse("api-schema"), {"format": "json"}).json()
    for path, operations in schema["paths"].items():
        for method, operation in operations.items():
            assert {"400", "401", "403", "404", "413", "429", "500"} <= set(operation["responses"]), (path, method)


def test_a_calibration_with_its_conditions_through_the_api(api, plate):
    calibration = plate.calibration
    base = {"camera": calibration.camera_id, "calibrator": calibration.configuration.calibrator_id}
    before = counts()
    response = api.post(reverse("api-calibrations"), {**base, "resolving_power": [
        {"beta_deg": 15, "radial_lpmm": 50, "tangential_lpmm": 45},
        {"beta_deg": 7.5, "radial_lpmm": 53, "tangential_lpmm": 50}]}, format="json")
    assert response.status_code == 400 and counts() == before
    assert "the field angles must ascend" in response.json()["resolving_power"][0]
    response = api.post(reverse("api-calibrations"), {**base, "resolving_power": [{"beta_deg": 0}]}, format="json")
    assert response.status_code == 400 and "missing 'radial_lpmm'" in response.json()["resolving_power"][0]
    response = api.post(reverse("api-calibrations"), {**base, "resolving_power": [
        {"beta_deg": 0, "radial_lpmm": 10**400, "tangential_lpmm": 56}]}, format="json")
    assert response.status_code == 400 and counts() == before
    readings = [{"beta_deg": 0.0, "radial_lpmm": 56.0, "tangential_lpmm": 56.0}]
    response = api.post(reverse("api-calibrations"), {**base, "aperture": "f/5.6", "filter_wedge_arcsec": 3.5,
                                                      "resolving_power": [{**readings[0], "note": "x"}]},
                        format="json")
    assert response.status_code == 201, response.json()
    # stored as its three numbers, nothing else
    assert response.json()["resolving_power"] == readings and response.json()["aperture"] == "f/5.6"


def test_text_is_stored_as_a_page_saves_it_again(api, client, technician):
    """An outside tester's case: a name with a line break and an address with CR LF, posted to the API, were
    changed by the next unchanged save of the page (a browser drops the one and posts the other as CR LF)."""
    from calibration.models import Customer

    refused = api.post(reverse("api-customers"), {"name": "Line\nBreak Aerial", "address": "x"}, format="json")
    assert refused.status_code == 400 and "no line break" in str(refused.json())
    assert not Customer.objects.filter(name__startswith="Line").exists()
    made = api.post(reverse("api-customers"), {"name": "Aero", "address": "Field 1\r\nHangar 2\rGate 3",
                                               "contact": "x@y"}, format="json")
    assert made.status_code == 201
    customer = Customer.objects.get(pk=made.json()["id"])
    assert customer.address == "Field 1\nHangar 2\nGate 3"
    client.force_login(technician)
    client.post(reverse("calibration:customer-edit", args=[customer.pk]), {
        "name": "Aero", "address": "Field 1\r\nHangar 2\r\nGate 3", "contact": "x@y"})  # as a browser posts it
    customer.refresh_from_db()
    assert customer.address == "Field 1\nHangar 2\nGate 3" and customer.history.count() == 1


def test_equipment_in_use_keeps_its_kind(calibration, people):
    from calibration import services as lab
    from equipment.models import Equipment
    from tests.factories import a_comparator

    comparator = a_comparator()
    lab.record_update(obj=calibration, fields={"comparator": comparator}, user=people["tech"])
    with pytest.raises(lab.RecordRefused, match="is recorded as used by calibration"):
        lab.record_update(obj=comparator, fields={"kind": "thermometer"}, user=people["tech"])
    assert Equipment.objects.get(pk=comparator.pk).kind == "comparator"
