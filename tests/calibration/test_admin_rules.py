"""The admin keeps the services' rules and answers a refusal as a form error, never a 500 (issue #23): a
reduced calibration's configuration does not change, and a plate never moves to another calibration."""

from django.contrib.auth.models import User
from django.urls import reverse

from calibration import services as lab
from calibration.models import Plate
from tests.factories import PASSWORD, SEED, lab_configuration, new_calibration


def test_a_refused_configuration_change_is_a_form_error_in_the_admin(client, calibration):
    other = lab_configuration(SEED, serial="OTHER-1")
    client.force_login(User.objects.create_superuser("root", password=PASSWORD))
    url = reverse("admin:calibration_calibration_change", args=[calibration.pk])
    form = {"camera": calibration.camera_id, "configuration": other.pk, "received_on": "2026-12-01",
            "calibrated_on": "2026-12-02", "temperature_c": "20.5", "cfl_criterion": calibration.cfl_criterion,
            "fit_min_deg": str(calibration.fit_min_deg), "resolving_power": "[]"}
    response = client.post(url, form)
    assert response.status_code == 200
    assert "has reduced plates: its calibrator configuration cannot change" in response.content.decode()
    calibration.refresh_from_db()
    assert calibration.configuration_id != other.pk


def test_a_plate_never_moves_to_another_calibration(client, calibration, issued, people):
    plate = Plate.objects.get(calibration=calibration)
    draft = new_calibration(calibration.configuration, user=people["tech"], serial="4712", upload=False)
    moving = draft.plates.create(label="9Z")
    try:
        lab.record_update(obj=moving, fields={"calibration": issued.calibration})
    except lab.RecordRefused as refused:
        assert "never move to another calibration" in str(refused)
    else:
        raise AssertionError("the plate moved")
    assert Plate.objects.get(pk=moving.pk).calibration == draft
    client.force_login(User.objects.create_superuser("root", password=PASSWORD))
    page = client.get(reverse("admin:calibration_plate_change", args=[moving.pk])).content.decode()
    assert 'name="calibration"' not in page  # read-only there
    assert plate.calibration == calibration


def test_the_admins_add_form_puts_no_plate_into_an_issued_calibration(client, issued):
    """The same rule as the change form (issue #29, 8): an issued calibration's plates are what it certified."""
    calibration = issued.calibration
    plates = Plate.objects.count()
    client.force_login(User.objects.create_superuser("root", password=PASSWORD))
    response = client.post(reverse("admin:calibration_plate_add"), {
        "calibration": calibration.pk, "label": "9Z", "orientation_deg": "0", "notes": ""})
    assert response.status_code == 200 and "its plates and records no longer change" in response.content.decode()
    assert Plate.objects.count() == plates
    try:
        lab.record_create(model=Plate, fields={"calibration": calibration, "label": "9Y", "orientation_deg": 0.0})
    except lab.CalibrationFrozen:
        pass
    else:
        raise AssertionError("a plate was added to an issued calibration")
    assert Plate.objects.count() == plates
