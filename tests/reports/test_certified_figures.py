"""The certified figures of a stored calibration: page, API, parameters, stored evaluations, refusals."""

import pytest
from django.urls import reverse
from rest_framework.test import APIClient

from calibration import services as lab
from calibration.models import Calibration, CertifiedEvaluation, Plate
from calibration.reduction import adjust_calibration
from reports import services
from reports.certification import NotCertifiable, certified_figures
from reports.services import certified_evaluation
from tests.factories import new_calibration


@pytest.fixture
def two_plates(lab_setup, seed_dir, people):
    return new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A", "2B"))


def test_the_api_answers_the_adjustment_of_all_plates(two_plates, people, seed_calibrator, seed_plates):
    api = APIClient()
    api.force_authenticate(people["reviewer"])
    response = api.get(reverse("api-calibration-certified", args=[two_plates.pk]))
    assert response.status_code == 200
    document = response.json()
    # the calibration's temperature, 20.5 degC, corrects nothing: the configuration states 0 ppm/K
    expected = adjust_calibration(seed_calibrator, seed_plates, u_beta_deg=1 / 3600, temperature_c=20.5)
    assert document["cfl_mm"]["value"] == pytest.approx(expected.cfl_mm.value, abs=1e-12)
    assert [p["label"] for p in document["plates"]] == ["1A", "2B"]
    assert document["point_of_symmetry_mm"]["y"]["standard_uncertainty"] == pytest.approx(
        expected.point_of_symmetry_mm[1].standard_uncertainty)
    assert document["inputs"] == {"u_r_mm": 0.002, "u_beta_deg": pytest.approx(1 / 3600), "u_center_mm": 0.001,
                                  "scale_ppm": 0.0, "flatness_mm": 0.0, "platen_flatness_mm": 0.0,
                                  "u_tip_repeat_deg": 0.0,
                                  "u_temperature_c": 0.0, "decentring_mm": 0.0, "temperature_c": 20.5,
                                  "expansion_ppm_per_k": 0.0, "asymmetry": "test"}
    assert document["distortion_model"]["asymmetry_used"]  # the seed's diameters differ


def test_the_api_answers_404_while_a_plate_lacks_its_reduction(two_plates, people):
    Plate.objects.create(calibration=two_plates, label="3C", orientation_deg=90.0)
    api = APIClient()
    api.force_authenticate(people["tech"])
    response = api.get(reverse("api-calibration-certified", args=[two_plates.pk]))
    assert response.status_code == 404
    assert "plate 3C has no reduction yet" in response.json()["detail"]
    assert api.get(reverse("api-calibration-certified", args=[99999])).status_code == 404


def test_an_evaluation_is_stored_once_and_follows_the_parameters(two_plates):
    first = certified_figures(two_plates)
    assert not CertifiedEvaluation.objects.exists()  # a read stores nothing
    assert certified_evaluation(calibration=two_plates).result == first == certified_figures(two_plates)
    assert certified_evaluation(calibration=two_plates) == CertifiedEvaluation.objects.get(calibration=two_plates)
    Calibration.objects.filter(pk=two_plates.pk).update(cfl_criterion="least-squares")
    two_plates.refresh_from_db()
    again = certified_evaluation(calibration=two_plates).result
    assert again["cfl_criterion"] == "least-squares" and again["cfl_mm"]["value"] != first["cfl_mm"]["value"]
    assert CertifiedEvaluation.objects.filter(calibration=two_plates).count() == 2


def test_the_configurations_own_uncertainties_are_used(seed_dir, people, lab_setup):
    configuration = lab.calibrator_configuration_create(
        calibrator=lab_setup.calibrator, file=lab.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv")
                                                              .read_bytes()),
        uncertainties={"u_r_mm": 0.003, "scale_ppm": 3.0, "u_tip_repeat_deg": 0.0005, "expansion_ppm_per_k": -2.0})
    calibration = new_calibration(configuration, seed_dir, people["tech"], plates=("1A", "2B"))
    document = certified_figures(calibration)
    inputs = document["inputs"]
    assert inputs["u_r_mm"] == 0.003 and inputs["scale_ppm"] == 3.0 and inputs["u_tip_repeat_deg"] == 0.0005
    assert inputs["expansion_ppm_per_k"] == -2.0 and inputs["temperature_c"] == 20.5
    # a stated u(r) of 3 um does not make the seed's check pass: it stays failed, to be decided by a person
    assert document["model_check"]["failed"]


def test_the_page_shows_the_certified_figures_and_warns_when_the_plates_disagree(client, two_plates, people):
    client.force_login(people["reviewer"])
    page = client.get(two_plates.get_absolute_url()).content.decode()
    assert "Certified figures" in page and "PoS x, from the PPA</td>" in page
    assert "The model check failed." in page  # u(r) 0.002 mm: sigma0 1.9 with the 2-theta term
    assert "Terms used: <strong>K1, K2, K3, e3, e5</strong>" in page and "F test of nested models" in page
    assert "Type A from the plates" in page and "Correlation of the coefficients" in page
    assert "Uncertainty budget" in page and "calibrated collimator angles (common to every plate)" in page
    assert "model discrepancy" in page


def test_one_orientation_says_the_point_of_symmetry_is_not_determined(client, calibration, people):
    client.force_login(people["tech"])
    page = client.get(calibration.get_absolute_url()).content.decode()
    assert "not determined: the plates span one orientation" in page


def test_a_calibration_moved_to_another_configuration_is_not_certified(two_plates, people, seed_dir):
    """A certificate may not name a calibrator its figures were not computed with."""
    other = lab.calibrator_configuration_create(
        calibrator=two_plates.configuration.calibrator,
        file=lab.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()))
    Calibration.objects.filter(pk=two_plates.pk).update(configuration=other)
    two_plates.refresh_from_db()
    with pytest.raises(NotCertifiable, match="plate 1A was reduced on another calibrator configuration"):
        certified_figures(two_plates)
    with pytest.raises(services.WorkflowError, match="certified figures cannot be computed"):
        services.calibration_submit(calibration=two_plates, user=people["tech"])
    two_plates.refresh_from_db()
    assert two_plates.status == Calibration.Status.IN_PROGRESS
