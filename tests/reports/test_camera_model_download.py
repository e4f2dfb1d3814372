"""The camera model of an issued certificate, downloaded by its customer (portal, API) and by the lab:
the file the libraries read, its name, and a 400 or a message with the reason when there is none."""

import cv2
import numpy as np
import pytest
from django.test import Client
from django.urls import reverse
from rest_framework.test import APIClient

from calibration import services as lab
from reports import services as workflow
from reports.readiness import readiness
from tests import factories
from tests.factories import PASSWORD, issue, module_world, new_calibration


@pytest.fixture(scope="module")
def world(django_db_setup, django_db_blocker, tmp_path_factory):
    """One issued two-plate certificate with fiducial files for the module, rolled back at its end."""
    media = tmp_path_factory.mktemp("media")
    with module_world(django_db_blocker, media):
        staff, configuration = factories.people(), factories.lab_configuration()
        calibration = new_calibration(configuration, user=staff["tech"], plates=("1A", "2B"), fiducials=True)
        lab.record_update(obj=calibration.camera, fields={"format": "230 x 230 mm"}, user=staff["tech"])
        yield {"people": staff, "configuration": configuration, "certificate": issue(calibration, staff),
               "media": media}


@pytest.fixture
def media_root(settings, world):
    settings.MEDIA_ROOT = world["media"]
    return world["media"]


@pytest.fixture
def people(db, world):
    return world["people"]


@pytest.fixture
def lab_setup(db, world):
    return world["configuration"]


@pytest.fixture
def certificate(db, world):
    return world["certificate"]


def customer_api(username, customer):
    workflow.customer_invite(customer=customer, username=username, password=PASSWORD)
    api = APIClient()
    token = api.post(reverse("api-token"), {"username": username, "password": PASSWORD}, format="json").json()
    api.credentials(HTTP_AUTHORIZATION=f"Token {token['token']}")
    return api


def test_the_customer_downloads_the_opencv_model_of_their_certificate(certificate):
    api = customer_api("ops", certificate.customer)
    url = reverse("api-certificate-camera-model", args=[certificate.number])
    response = api.get(url, {"format": "opencv", "pixel_mm": "0.012"})
    assert response.status_code == 200, response.content
    assert response["Content-Disposition"] == f'attachment; filename="{certificate.number}-rev0-opencv.yml"'
    storage = cv2.FileStorage(response.content.decode(), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    matrix = storage.getNode("camera_matrix").mat()
    document = certificate.certified.result
    # fx is the principal distance in pixels; the principal point the point of symmetry, FC at the image centre
    assert matrix[0, 0] == pytest.approx(document["principal_distance_mm"]["value"] / 0.012, rel=1e-9)
    width = int(storage.getNode("image_width").real())
    assert width == round(230 / 0.012)
    symmetry_x = document["fiducials"]["point_of_symmetry_mm"]["x"]["value"]
    assert matrix[0, 2] == pytest.approx((width - 1) / 2 + symmetry_x / 0.012, abs=1e-6)
    assert float(response["X-Fit-Max-Px"]) < 0.05

    for target, name in (("colmap", "cameras.txt"), ("metashape", "metashape.xml")):
        response = api.get(url, {"format": target, "pixel_mm": "0.02"})
        assert response.status_code == 200 and response["Content-Disposition"].endswith(f'-rev0-{name}"')
    assert b"FULL_OPENCV 11500 11500" in api.get(url, {"format": "colmap", "pixel_mm": "0.02"}).content


@pytest.mark.parametrize(("query", "reason"), [
    ({"format": "dng", "pixel_mm": "0.012"}, "unknown format 'dng'; expected one of opencv, colmap, metashape"),
    ({"format": "opencv"}, "pixel_mm must be a number in mm"),
    ({"format": "opencv", "pixel_mm": "twelve"}, "pixel_mm must be a number in mm"),
    ({"format": "opencv", "pixel_mm": "-1"}, "pixel_mm must be a pixel size in mm from 0.001 to 1"),
    ({"format": "opencv", "pixel_mm": "nan"}, "pixel_mm must be a pixel size"),
])
def test_a_bad_request_is_400_with_the_reason(certificate, query, reason):
    api = customer_api("ops", certificate.customer)
    response = api.get(reverse("api-certificate-camera-model", args=[certificate.number]), query)
    assert response.status_code == 400 and reason in response.json()["detail"]


def test_another_customer_gets_404_and_a_certificate_without_fiducials_says_why(certificate, lab_setup, people):
    other = lab.record_create(model=type(certificate.customer), fields={"name": "Someone Else"})
    api = customer_api("stranger", other)
    url = reverse("api-certificate-camera-model", args=[certificate.number])
    assert api.get(url, {"format": "opencv", "pixel_mm": "0.012"}).status_code == 404

    calibration = new_calibration(lab_setup, user=people["tech"], serial="4712")  # no fiducial files
    lab.record_update(obj=calibration.camera, fields={"format": "230 x 230 mm"}, user=people["tech"])
    plain = issue(calibration, people)
    staff = APIClient()
    staff.force_authenticate(people["tech"])
    response = staff.get(reverse("api-certificate-camera-model", args=[plain.number]),
                         {"format": "opencv", "pixel_mm": "0.012"})
    assert response.status_code == 400
    assert "places no point of symmetry in the fiducial frame" in response.json()["detail"]
    # the pages say why instead of offering a form that would fail (issue #22, 13)
    client = Client()
    client.force_login(workflow.customer_invite(customer=plain.customer, username="ops2", password=PASSWORD))
    page = client.get(reverse("reports:portal-camera", args=[plain.calibration.camera_id])).content.decode()
    assert f"No camera model from {plain.number}: the certificate places no point of symmetry" in page
    assert 'name="pixel_mm"' not in page


def test_the_portal_and_the_lab_pages_offer_the_model(client, certificate, people):
    client.force_login(workflow.customer_invite(customer=certificate.customer, username="ops", password=PASSWORD))
    camera = certificate.calibration.camera
    page = client.get(reverse("reports:portal-camera", args=[camera.pk])).content.decode()
    action = reverse("reports:portal-camera-model", args=[certificate.number])
    assert f'action="{action}"' in page and 'name="pixel_mm"' in page
    response = client.get(action, {"format": "metashape", "pixel_mm": "0.012", "revision": "0"})
    assert response.status_code == 200 and b"<projection>frame</projection>" in response.content
    refused = client.get(action, {"format": "metashape", "pixel_mm": "0"}, follow=True)
    assert refused.redirect_chain[-1][0] == reverse("reports:portal-camera", args=[camera.pk])
    assert "No camera model for" in refused.content.decode() and "pixel_mm must be a pixel size" in \
        refused.content.decode()

    client.force_login(people["reviewer"])
    page = client.get(certificate.calibration.get_absolute_url()).content.decode()
    assert f'action="{reverse("reports:camera-model", args=[certificate.number])}"' in page
    response = client.get(reverse("reports:camera-model", args=[certificate.number]),
                          {"format": "colmap", "pixel_mm": "0.012"})
    lines = [line for line in response.content.decode().splitlines() if not line.startswith("#")]
    assert response.status_code == 200 and lines[0].startswith("1 FULL_OPENCV 19167 19167")
    assert np.isfinite([float(v) for v in lines[0].split()[4:]]).all()


def test_a_camera_without_a_format_is_said_before_issue_to_the_staff_and_in_the_customers_words(lab_setup, people):
    """#31, 6: "the format '', not as 'W x H mm'" reached the signatory and the customer raw. The camera form
    says a camera model needs the format, readiness says so as an advisory, the lab's page says what to do and
    the portal says it in the customer's words."""
    calibration = new_calibration(lab_setup, user=people["tech"], serial="4713", plates=("1A", "2B"),
                                  fiducials=True)
    assert calibration.camera.format == ""
    staff = Client()
    staff.force_login(people["tech"])
    form = staff.get(reverse("calibration:camera-edit", args=[calibration.camera_id])).content.decode()
    assert "customer&#x27;s camera-model files (OpenCV, COLMAP, Metashape) need it" in form
    advisory = {item.key: item for item in readiness(calibration).advisory}["no_format"]
    assert advisory.reason == ("the camera has no image format (W x H mm): the certificate will offer no "
                               "camera-model files")
    page = staff.get(calibration.get_absolute_url()).content.decode()
    assert "The camera has no image format (W x H mm): the certificate will offer no camera-model files." in page
    certificate = issue(calibration, people)
    page = staff.get(calibration.get_absolute_url()).content.decode().replace("&#x27;", "'")
    assert (f"No camera model from {certificate.number}: the certificate states no image format (the camera's "
            "record had none when it was issued), and a camera model needs the image's size: enter the format "
            "on the camera and issue an administrative amendment.") in page
    assert "'W x H mm'" not in page and 'name="pixel_mm"' not in page
    customer = Client()
    customer.force_login(workflow.customer_invite(customer=certificate.customer, username="ops3",
                                                  password=PASSWORD))
    portal = customer.get(reverse("reports:portal-camera", args=[calibration.camera_id])).content.decode()
    assert (f"No camera model from {certificate.number}: the certificate does not state your camera&#x27;s image "
            "format (width x height), which a camera model needs; the laboratory can state it in an amendment of "
            "the certificate.") in portal
    assert "administrative amendment" not in portal and "W x H" not in portal


def test_a_format_is_one_registration_the_pages_the_api_its_schema_and_the_readme_read(client, certificate, people,
                                                                                        monkeypatch):
    from calibration.reduction import camera_model
    from tests.servers import ROOT

    readme = (ROOT / "README.md").read_text()
    for format_ in camera_model.FORMATS.values():  # the docs name each registered format and its file
        assert format_.file_name in readme and format_.label.split(" (")[0] in readme, format_.name
    staff = APIClient()
    staff.force_authenticate(people["reviewer"])
    schema = staff.get(reverse("api-schema"), {"format": "json"}).json()
    operation = next(op["get"] for path, op in schema["paths"].items() if path.endswith("/camera-model"))
    assert sorted(next(p for p in operation["parameters"] if p["name"] == "format")["schema"]["enum"]) == sorted(
        camera_model.FORMATS)
    pixel = next(p for p in operation["parameters"] if p["name"] == "pixel_mm")["schema"]
    assert (pixel["minimum"], pixel["maximum"]) == (camera_model.MIN_PIXEL_MM, camera_model.MAX_PIXEL_MM)

    def plain(setup):  # a format of one registration: its fit writes the principal distance in pixels
        return camera_model.Fit("plain", "plain", setup.width, setup.height, {"f": setup.f_px}, 0.0, 0.0,
                                f"f_px = {setup.f_px:.3f}\n")

    monkeypatch.setitem(camera_model.FORMATS, "plain", camera_model.Format(
        "plain", "Plain text (f)", "plain.txt", "text/plain", "f in pixels", plain))
    client.force_login(people["reviewer"])
    page = client.get(certificate.calibration.get_absolute_url()).content.decode()
    assert '<option value="plain">Plain text (f)</option>' in page
    assert f'min="{camera_model.MIN_PIXEL_MM:g}" max="{camera_model.MAX_PIXEL_MM:g}"' in page
    response = staff.get(reverse("api-certificate-camera-model", args=[certificate.number]),
                         {"format": "plain", "pixel_mm": "0.01"})
    assert response.status_code == 200 and response["Content-Type"] == "text/plain; charset=utf-8"
    assert response["Content-Disposition"].endswith('-rev0-plain.txt"')
    f_mm = certificate.certified.result["principal_distance_mm"]["value"]
    assert response.content.decode() == f"f_px = {f_mm / 0.01:.3f}\n"
