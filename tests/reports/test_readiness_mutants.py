"""Each readiness rule held by a test that fails when the rule is broken (reports/readiness.py): whether an item
stands, whether it blocks, and what it says. These are the mutants tests/reports/test_readiness.py let through
(scripts/mutate.py's readiness row, 43 of 142 survived it): an item's blocking flag turned off, a boundary moved,
a condition negated."""

import datetime

import pytest

from calibration import services as lab
from calibration.models import Calibration, Reduction
from equipment.models import CalibratorConfiguration
from reports.readiness import readiness
from tests.factories import SEED_2B, a_comparator, decided


def items(calibration) -> dict:
    return {item.key: item for item in readiness(calibration).items}


def blocks(calibration, key: str) -> bool:
    found = items(calibration)
    assert key in found, (key, sorted(found))
    return found[key].blocking


def test_a_plate_without_a_reduction_blocks_and_alone_it_cannot_be_certified(calibration, people):
    lab.plate_create(calibration=calibration, label="2B", orientation_deg=180.0, user=people["tech"])
    assert blocks(calibration, "unreduced_plate")
    assert "plate 2B has no reduction yet" in readiness(calibration).refusal()
    Reduction.objects.filter(plate__calibration=calibration).delete()  # no plate reduced: nothing to certify
    found = items(calibration)
    assert found["not_certifiable"].blocking and "cannot be computed" in found["not_certifiable"].reason


def test_a_plate_reduced_on_another_configuration_blocks(calibration):
    other = CalibratorConfiguration.objects.get(pk=calibration.configuration_id)
    other.pk, other.sha256 = None, "0" * 64
    other.save()
    Reduction.objects.filter(plate__calibration=calibration).update(configuration=other)
    assert blocks(calibration, "other_configuration")


def test_a_named_reading_blocks_until_a_reviewer_decides(calibration, people, seed_dir):
    """A 30 um blunder in one r of plate 1A: the blunder test names it, and it blocks; the decision that keeps it
    (with the Birge scaling the failed check needs) turns it into an advisory that names the decision."""
    header, first, *rows = (seed_dir / "I-II.csv").read_text().splitlines()
    bank, beta, r = first.split(",")
    blundered = "\n".join([header, f"{bank},{beta},{float(r) + 0.030:.4f}", *rows]) + "\n"
    plate = calibration.plates.get(label="1A")
    lab.rtables_upload(plate=plate, files=[lab.UploadedFile("I-II.csv", blundered.encode())], user=people["tech"])
    assert blocks(calibration, "readings_named") and "readings_named_kept" not in items(calibration)
    decided(calibration, people)
    found = items(calibration)
    assert "readings_named" not in found and not found["readings_named_kept"].blocking
    assert "kept by" in found["readings_named_kept"].reason


@pytest.mark.parametrize(("temperature_c", "stands"), [(None, False), (20.0, False), (20.5, True), (19.0, True),
                                                       (21.0, True)])
def test_away_from_20_c_an_unstated_expansion_blocks(calibration, settings, temperature_c, stands):
    settings.LAB_EXPANSION_STATED = False  # and the configuration states none: the setting's default 0
    CalibratorConfiguration.objects.filter(pk=calibration.configuration_id).update(expansion_ppm_per_k=None)
    Calibration.objects.filter(pk=calibration.pk).update(temperature_c=temperature_c)
    calibration.refresh_from_db()
    found = items(calibration)
    assert ("expansion_unstated" in found) == stands
    if stands:
        assert found["expansion_unstated"].blocking and f"measured at {temperature_c:g} °C" in \
            found["expansion_unstated"].reason
        settings.LAB_EXPANSION_STATED = True
        assert "expansion_unstated" not in items(calibration)


def test_an_input_without_evidence_blocks_a_real_laboratory_and_is_illustrative_in_a_demo(calibration, settings):
    settings.LAB_UNCERTAINTY_EVIDENCE = {}
    demo = items(calibration)
    assert not demo["inputs_illustrative"].blocking and "inputs_without_evidence" not in demo
    settings.LAB_DEMO, settings.LAB_ADDRESS = False, "1 Test Road, Test Town"
    real = items(calibration)
    assert real["inputs_without_evidence"].blocking and "inputs_illustrative" not in real


def test_a_laboratory_without_a_name_or_without_an_address_blocks(calibration, settings):
    settings.LAB_DEMO = False
    for name, address in (("Lab", ""), ("", "1 Test Road"), (" ", " ")):
        settings.LAB_NAME, settings.LAB_ADDRESS = name, address
        assert blocks(calibration, "laboratory_unset"), (name, address)
    settings.LAB_NAME, settings.LAB_ADDRESS = "Lab", "1 Test Road"
    assert "laboratory_unset" not in items(calibration)


@pytest.mark.parametrize("country", ["XX", "", "de", "DEU", "ZZ"])
def test_a_laboratory_country_that_is_not_iso_3166_alpha_2_blocks_with_its_reason(calibration, settings, country):
    """#33, 2: PTB's rule checker refuses XX (the old default) and any code ISO 3166-1 does not assign; readiness
    names it, in a demo too (whose own country is real), and a real country clears it."""
    settings.LAB_COUNTRY = country
    found = items(calibration)
    assert found["laboratory_country"].blocking
    assert "LAB_COUNTRY" in found["laboratory_country"].reason
    assert ("not set" if not country else f"{country!r} (LAB_COUNTRY) is not an ISO 3166-1 alpha-2") in \
        found["laboratory_country"].reason
    settings.LAB_COUNTRY = "DE"
    assert "laboratory_country" not in items(calibration)


def test_the_demo_states_a_real_country_and_production_none_until_it_is_set(monkeypatch):
    """The settings' defaults: a demo laboratory's country is a real code; production's is empty (so readiness
    blocks) unless LAB_COUNTRY is set, which is read as the code it is."""
    import importlib

    from common.countries import is_country_code
    from config.settings import base

    assert base.LAB_DEMO and is_country_code(base.LAB_COUNTRY) and base.LAB_COUNTRY == base.LAB_DEMO_COUNTRY
    monkeypatch.delenv("LAB_COUNTRY", raising=False)
    monkeypatch.setenv("LAB_DEMO", "0")
    assert importlib.reload(base).LAB_COUNTRY == ""
    monkeypatch.setenv("LAB_COUNTRY", " fr ")
    assert importlib.reload(base).LAB_COUNTRY == "FR"
    monkeypatch.undo()
    importlib.reload(base)


def test_a_signing_key_that_cannot_sign_blocks(calibration, settings):
    settings.SIGNING_KEY_FILE, settings.SIGNING_CERT_FILE = "/no/such/key.pem", "/no/such/cert.pem"
    assert blocks(calibration, "signing_key_unusable")


def test_without_a_signing_key_a_real_laboratory_is_blocked_and_a_demo_told(calibration, settings):
    settings.SIGNING_KEY_FILE = settings.SIGNING_CERT_FILE = settings.SIGNING_CHAIN_FILE = ""
    assert not blocks(calibration, "signing_key_unset")
    settings.LAB_DEMO, settings.LAB_ADDRESS = False, "1 Test Road, Test Town"
    assert blocks(calibration, "signing_key_unset")
    settings.SIGNING_KEY_FILE = "/any"
    assert "signing_key_unset" not in items(calibration)


def test_equipment_due_on_the_calibrations_day_is_not_overdue_and_the_day_after_is(calibration):
    comparator = a_comparator()  # in force to 2027-01-15
    for day, overdue in ((datetime.date(2027, 1, 15), False), (datetime.date(2027, 1, 16), True)):
        Calibration.objects.filter(pk=calibration.pk).update(comparator=comparator, calibrated_on=day)
        CalibratorConfiguration.objects.filter(pk=calibration.configuration_id).update(calibration_due=day)
        calibration.refresh_from_db()
        assert ("comparator_overdue" in items(calibration)) == overdue, day


def test_the_advisories_say_plates_in_the_plural_only_for_more_than_one(lab_setup, seed_dir, people):
    from tests.factories import new_calibration

    one = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A",), serial="1")
    two = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A", "2B"), serial="2")
    assert items(one)["no_fiducials"].reason.startswith("no fiducial file for plate 1A: ")
    assert items(two)["no_fiducials"].reason.startswith("no fiducial file for plates 1A, 2B: ")


def test_a_camera_without_a_format_is_advised_and_one_with_it_is_not(calibration):
    camera = calibration.camera
    assert not blocks(calibration, "no_format")
    type(camera).objects.filter(pk=camera.pk).update(format="230 x 230 mm")
    calibration.refresh_from_db()
    assert "no_format" not in items(calibration)


@pytest.mark.parametrize(("second", "one"), [(180.0, False), (360.0, True), (0.0000004, True), (90.0, False)])
def test_one_orientation_is_the_same_angle_modulo_360(calibration, people, second, one):
    """A plate at 360 degrees is the plate at 0 turned a whole turn: still one orientation; at 180 or 90 it is
    another. Angles within a millionth of a degree are one (float noise of a typed angle)."""
    plate = lab.plate_create(calibration=calibration, label="1B", orientation_deg=second, user=people["tech"])
    lab.rtables_upload(plate=plate, user=people["tech"], files=[
        lab.UploadedFile(name, (SEED_2B / name).read_bytes()) for name in ("I-II.csv", "III-IV.csv")])
    assert ("one_orientation" in items(calibration)) == one


def test_a_repeat_is_named_once_against_the_first_plate_it_repeats(lab_setup, seed_dir, people):
    """Three plates of the same files: 3A repeats 1A, and 5A is named once per diameter (against 1A), not
    once more for every other plate it also equals."""
    from tests.factories import new_calibration

    calibration = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A", "3A", "5A"))
    reasons = [item.reason for item in readiness(calibration).blocking if item.key == "repeated_rtables"]
    assert reasons == [f"plate {label} repeats plate 1A's r-tables ({diameter}, the same file)"
                       for label in ("3A", "5A") for diameter in ("I-II", "III-IV")]


def test_every_plate_is_checked_after_one_without_a_reduction(calibration, people):
    """A plate with no reduction is named, and the plates after it are still checked (here one reduced with
    other parameters)."""
    first = calibration.plates.get(label="1A")
    lab.plate_create(calibration=calibration, label="0A", orientation_deg=0.0, user=people["tech"])
    Reduction.objects.filter(plate=first).update(fit_min_deg=22.5)
    found = [item.key for item in readiness(calibration).blocking]
    assert "unreduced_plate" in found and "other_parameters" in found


def test_files_the_configuration_no_longer_reads_are_still_compared_by_their_bytes(lab_setup, seed_dir, people):
    """The calibration moved to a configuration whose banks have other names (its r-tables no longer read on
    it): a repeat is still found, by the files' bytes, and readiness says what it can rather than failing."""
    from tests.factories import new_calibration

    calibration = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A", "3A"))
    renamed = bytes(lab_setup.content).decode().replace("\nIV,", "\nVIII,").replace("\nIII,", "\nVII,") \
        .replace("\nII,", "\nVI,").replace("\nI,", "\nV,").encode()
    other = lab.calibrator_configuration_create(calibrator=lab_setup.calibrator, user=people["tech"],
                                                file=lab.UploadedFile("renamed.csv", renamed))
    Calibration.objects.filter(pk=calibration.pk).update(configuration=other)
    calibration.refresh_from_db()
    reasons = [item.reason for item in readiness(calibration).blocking if item.key == "repeated_rtables"]
    assert reasons == ["plate 3A repeats plate 1A's r-tables (I-II, the same file)",
                       "plate 3A repeats plate 1A's r-tables (III-IV, the same file)"]


def test_a_signing_key_or_timestamp_authority_whose_certificate_has_expired_blocks(calibration, settings, tmp_path):
    """Their files readable, their dates past: each blocks, naming the certificate and its dates."""
    from reports.demo_keys import environment, make_demo_signer, make_demo_tsa

    then = datetime.datetime(2015, 1, 1, tzinfo=datetime.UTC)
    for name, value in environment(make_demo_signer(tmp_path / "signer", "Old Lab", now=then, years=2)).items():
        setattr(settings, name, value)
    unusable = [item for item in readiness(calibration).items if item.key == "signing_key_unusable"]
    assert all(item.blocking for item in unusable)  # the signer's certificate, and its root (valid to 2021)
    assert [item.reason.split(" is valid ")[1] for item in unusable] == ["from 2014-12-31 to 2016-12-31",
                                                                         "from 2014-12-31 to 2021-12-30"]
    settings.SIGNING_KEY_FILE = str(tmp_path / "none")  # unreadable: its own problem, never the authority's
    assert "timestamp_unusable" not in items(calibration)
    for name, value in environment(make_demo_tsa(tmp_path / "tsa", "Old Lab", now=then, years=2)).items():
        setattr(settings, name, value)
    stale = items(calibration)["timestamp_unusable"]
    assert stale.blocking and "the timestamp authority's certificate" in stale.reason
    assert "DEMO timestamp authority is valid from 2014-12-31 to 2016-12-31" in stale.reason
