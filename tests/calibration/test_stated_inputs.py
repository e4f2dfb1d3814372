"""Each stated input of the adjustment is declared once (calibration/reduction/adjustment/stated.py), and every
part of the project that takes one is made from that declaration: the adjustment's keywords and their check,
the configuration's fields and their seal, its form, the laboratory's settings, ``manage.py certify`` and the
certificate's list of inputs. Each test fails for an input missing from its part."""

import inspect
import json
import math

import pytest
from django.conf import settings
from django.core.exceptions import ValidationError
from django.urls import reverse

from audit import seals
from calibration.forms import CalibratorConfigurationForm
from calibration.reduction import adjust_calibration
from calibration.reduction.adjustment.options import Options
from calibration.reduction.adjustment.stated import CAMERA, CONFIGURATION, INPUTS, LABORATORY, stated_by
from equipment.models import CalibratorConfiguration
from reports.certification import INPUT_LABELS, uncertainty_sources
from reports.management.commands.certify import Command as Certify
from tests.calibration.test_certify_command import plate_args, run_certify


def test_every_input_is_a_keyword_of_the_adjustment_with_its_declared_default():
    parameters = inspect.signature(adjust_calibration).parameters
    for spec in INPUTS:
        assert parameters[spec.name].default == spec.default, spec.name
    assert {spec.name for spec in INPUTS} <= set(Options.__dataclass_fields__)


@pytest.mark.parametrize("spec", INPUTS, ids=lambda spec: spec.name)
def test_the_adjustment_refuses_each_input_outside_its_declared_bounds(seed_calibrator, seed_plates, spec):
    plates = [(0.0, seed_plates)]
    for value in (spec.maximum * 1.01 + 1e-9, spec.minimum - abs(spec.minimum) * 0.01 - 1e-9, math.nan):
        with pytest.raises(ValueError, match=spec.name):
            adjust_calibration(seed_calibrator, plates, **{spec.name: value})


def test_a_configuration_holds_a_bounded_field_for_each_input_it_states_and_its_seal_holds_them():
    sealed = set(seals.sealed_fields(CalibratorConfiguration))
    for spec in stated_by(CONFIGURATION):
        field = CalibratorConfiguration._meta.get_field(spec.name)
        assert field.null and field.help_text == spec.meaning, spec.name
        limits = {type(v).__name__: v.limit_value for v in field.validators if hasattr(v, "limit_value")}
        assert limits == {"MinValueValidator": spec.minimum, "MaxValueValidator": spec.maximum}, spec.name
        assert spec.name in sealed, spec.name
        with pytest.raises(ValidationError):  # not a number is no uncertainty
            field.run_validators(math.nan)
    stated = {spec.name for spec in stated_by(CONFIGURATION)}
    assert {spec.name for spec in INPUTS} - stated == {spec.name for spec in (*stated_by(CAMERA),
                                                                            *stated_by(LABORATORY))}


def test_the_configuration_form_asks_each_input_within_its_bounds():
    form = CalibratorConfigurationForm()
    for spec in stated_by(CONFIGURATION):
        field = form.fields[spec.name]
        assert (field.min_value, field.max_value, field.required) == (spec.minimum, spec.maximum, False)
        assert spec.unit in field.label
    assert form.UNCERTAINTIES == tuple(spec.name for spec in stated_by(CONFIGURATION))


def test_the_laboratory_has_a_setting_for_each_input_with_the_declared_default():
    for spec in INPUTS:  # the test settings change none of them
        assert getattr(settings, spec.setting) == spec.default, spec.setting


def test_the_command_takes_each_input_by_its_flag_into_the_adjustment(seed_dir):
    parser = Certify().create_parser("manage.py", "certify")
    flags = {option for action in parser._actions for option in action.option_strings}
    assert {spec.flag for spec in INPUTS} <= flags
    given = {spec.name: spec.minimum + (spec.maximum - spec.minimum) * 1e-4 * (i + 1) for i, spec in enumerate(INPUTS)}
    args = [arg for spec in INPUTS for arg in (spec.flag, repr(given[spec.name]))]
    status, out, err = run_certify(*plate_args(seed_dir, "0", "180"), "--json", "--asymmetry", "never", *args)
    assert status == 0, err
    inputs = json.loads(out)["inputs"]
    for name, value in given.items():
        if name != "u_fiducial_mm":  # the fiducial frame's own input (no fiducial files here)
            assert inputs[name] == pytest.approx(value, rel=1e-12), name


def test_the_certificate_names_each_input_and_the_calibrator_page_shows_those_it_states(client, people, lab_setup,
                                                                                     plate):
    assert set(INPUT_LABELS) == {spec.name for spec in INPUTS}
    rows = uncertainty_sources(plate.calibration)
    assert sorted(row["input"] for row in rows) == sorted(spec.name for spec in INPUTS)
    assert all(row["label"] == INPUT_LABELS[row["input"]][0] for row in rows)
    client.force_login(people["tech"])
    page = client.get(reverse("calibration:calibrator", args=[lab_setup.calibrator_id])).content.decode()
    for spec in stated_by(CONFIGURATION):
        assert f"{spec.label} " in page.replace("&#x27;", "'"), spec.name


def test_the_api_takes_each_input_a_configuration_states_and_refuses_one_out_of_bounds(lab_setup, people, seed_dir):
    from django.core.files.uploadedfile import SimpleUploadedFile
    from rest_framework.test import APIClient

    from tests.factories import grant

    api = APIClient()
    api.force_authenticate(grant(people["tech"], "Lab administrator"))
    url = reverse("api-calibrator-configurations", args=[lab_setup.calibrator_id])

    def post(**values):
        calibrator = SimpleUploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes(), "text/csv")
        return api.post(url, {"file": calibrator, **values}, format="multipart")

    count = CalibratorConfiguration.objects.count()
    for name, value in (("u_r_mm", "nan"), ("u_r_mm", "abc"), ("scale_ppm", "1e9"), ("u_beta_deg", "-1"),
                        ("expansion_ppm_per_k", "inf")):
        response = post(**{name: value})
        assert response.status_code == 400 and name in response.content.decode(), (name, value)
    assert CalibratorConfiguration.objects.count() == count
    given = {spec.name: (spec.minimum + spec.maximum) / 1e3 for spec in stated_by(CONFIGURATION)}
    assert post(**{name: repr(value) for name, value in given.items()}).status_code == 201
    made = CalibratorConfiguration.objects.latest()
    assert {name: getattr(made, name) for name in given} == pytest.approx(given)
