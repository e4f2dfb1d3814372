"""A reading gone wrong is named where a person works (#30, 3): the readiness list blocks and names the file,
line, bank and angle, the plate page says it, a reviewer's decision to keep it lets the calibration go on and
the certificate says it was kept, and a corrected r-table clears it. The camera's recorded platen flatness
reaches the budget as one dome common to every plate (#30, 1)."""

import datetime
import subprocess

import pytest

from calibration import services as lab
from calibration.selectors import active_rtables
from common import storage
from reports import services as workflow
from reports.certification import certified_figures, uncertainty_sources
from reports.readiness import readiness
from reports.services import WorkflowError
from tests.factories import PASSWORD, SEED_2B, accepted, new_calibration, seed_files


def with_a_blunder():
    """Plate 1A's r-tables with bank I's r at 30 degrees read 30 um long (line 4 of I-II.csv)."""
    good = seed_files()
    content = good[0].content.replace(b"I,30,88.313", b"I,30,88.343")
    assert content != good[0].content
    return [lab.UploadedFile("I-II.csv", content), good[1]]


@pytest.fixture
def blundered(lab_setup, people):
    calibration = new_calibration(lab_setup, user=people["tech"], plates=("1A", "2B"), upload=False)
    one, two = calibration.plates.order_by("label")
    lab.rtables_upload(plate=one, files=with_a_blunder(), user=people["tech"])
    lab.rtables_upload(plate=two, files=seed_files(SEED_2B), user=people["tech"])
    return calibration


def pdf_text(pdf: bytes, tmp_path) -> str:
    path = tmp_path / "named.pdf"
    path.write_bytes(pdf)
    return " ".join(subprocess.run(["pdftotext", str(path), "-"], capture_output=True, check=True,
                                   text=True).stdout.split())


def test_a_blunder_blocks_and_is_named_until_a_reviewer_keeps_it(blundered, people, client, tmp_path):
    items = {item.key: item for item in readiness(blundered).items}
    named = items["readings_named"]
    assert named.blocking
    assert "plate 1A, I-II.csv line 4, bank I at 30°: +33.6 µm" in named.reason
    client.force_login(people["tech"])
    plate_page = client.get(blundered.plates.get(label="1A").get_absolute_url()).content.decode()
    found = plate_page.split('id="named-readings"')[1].split("</div>")[0]
    assert "I-II.csv line 4, bank I at 30°" in found
    other_page = client.get(blundered.plates.get(label="2B").get_absolute_url()).content.decode()
    assert 'id="named-readings"' not in other_page
    with pytest.raises(WorkflowError, match="Not ready"):
        workflow.calibration_submit(calibration=blundered, user=people["tech"])

    # "keep the named readings" does not settle a failed model check (the seed's fails)
    workflow.model_check_decide(calibration=blundered, user=people["reviewer"], decision="issue_kept",
                                cause="The comparator's printout shows 88.343.")
    keys = {item.key: item.blocking for item in readiness(blundered).items}
    assert keys["model_check_failed"] and keys["readings_named"]
    workflow.model_check_decide(calibration=blundered, user=people["reviewer"], decision="issue_scaled",
                                cause="The comparator's printout shows 88.343; the diameters differ on both plates.")
    keys = {item.key: item.blocking for item in readiness(blundered).items}
    assert keys == {**keys, "model_check_decided": False, "readings_named_kept": False}
    assert readiness(blundered).ready

    issued = workflow.certificate_issue(calibration=accepted(blundered, people), user=people["signatory"],
                                        password=PASSWORD)
    text = pdf_text(storage.read(issued.stored_as, issued.sha256), tmp_path)
    assert "Readings named by the blunder test and kept: plate 1A, I-II.csv line 4, bank I at 30°" in text
    # each plate alone beside the certified figures, and what the other CFL criterion would give (#30, 2 and 7)
    assert "Each plate adjusted alone" in text and "Cochran's Q of the plates adjusted alone" in text
    assert "by the least-squares criterion, a CFL of" in text
    client.force_login(people["reviewer"])
    page = client.get(blundered.get_absolute_url()).content.decode()
    table = page.split('id="plates-alone"')[1].split("</table>")[0]
    for plate in certified_figures(blundered)["plates"]:
        assert f"<td>{plate['label']}</td>" in table and f"{plate['alone']['en']['cfl']:.2f}".replace("-", "") in table


def test_a_corrected_r_table_clears_the_named_reading(blundered, people):
    assert certified_figures(blundered)["outliers"]
    lab.rtables_upload(plate=blundered.plates.get(label="1A"), files=seed_files()[:1], user=people["tech"])
    assert [r.file_name for r in active_rtables(blundered.plates.get(label="1A"))] == ["I-II.csv", "III-IV.csv"]
    assert not certified_figures(blundered)["outliers"]
    assert "readings_named" not in {item.key for item in readiness(blundered).items}


def test_the_cameras_platen_flatness_is_one_dome_common_to_every_plate(lab_setup, people):
    calibration = new_calibration(lab_setup, user=people["tech"], plates=("1A", "2B"))
    before = certified_figures(calibration)
    assert before["inputs"]["platen_flatness_mm"] == 0.0
    lab.record_update(obj=calibration.camera, fields={"platen_flatness_mm": 0.004}, user=people["tech"])
    calibration.refresh_from_db()
    after = certified_figures(calibration)
    assert after["inputs"]["platen_flatness_mm"] == 0.004
    line = next(line for line in after["budget"] if line["source"].startswith("platen flatness"))
    assert "common to every plate" in line["source"] and line["cfl_mm"] > 0.002
    assert after["cfl_mm"]["standard_uncertainty"] > before["cfl_mm"]["standard_uncertainty"]
    source = next(s for s in uncertainty_sources(calibration) if s["input"] == "platen_flatness_mm")
    assert source["value"] == 0.004 and source["source"] == "camera 4711's recorded platen flatness"


def test_away_from_20_degrees_the_expansion_must_be_stated(people):
    """#30, 5: a calibration at 20.5 degC on a configuration that states no expansion is not ready (the
    correction to 20 degC would be a silent 0); stated on the configuration, it is corrected and printed."""
    from tests.factories import lab_configuration

    unstated = lab.calibrator_configuration_create(
        calibrator=lab_configuration(serial="SEED-U").calibrator, file=lab.UploadedFile(
            "calibrator.csv", (SEED_2B.parent / "seed-plate-1A" / "calibrator.csv").read_bytes()), user=None)
    calibration = new_calibration(unstated, user=people["tech"], serial="4712")
    item = next(item for item in readiness(calibration).items if item.key == "expansion_unstated")
    assert item.blocking and "20.5 °C" in item.reason
    lab.record_update(obj=calibration, fields={"temperature_c": 20}, user=people["tech"])
    calibration.refresh_from_db()
    assert "expansion_unstated" not in {item.key for item in readiness(calibration).items}

    stated = new_calibration(lab_configuration(serial="SEED-S"), user=people["tech"], serial="4713")
    assert "expansion_unstated" not in {item.key for item in readiness(stated).items}


def test_outside_a_demo_an_input_without_evidence_blocks(calibration, settings):
    """#30, 4: every Type B input names its evidence; outside a demo one without it blocks, in a demo it is
    printed as illustrative."""
    # the configuration's evidence is its traceability with its calibration date: here without the date
    lab.record_update(obj=calibration.configuration, fields={"calibrated_on": None}, user=None)
    calibration.refresh_from_db()
    items = {item.key: item for item in readiness(calibration).items}
    assert not items["inputs_illustrative"].blocking and "inputs_without_evidence" not in items
    settings.LAB_DEMO = False
    item = next(item for item in readiness(calibration).items if item.key == "inputs_without_evidence")
    assert item.blocking and "u(r) 0.002 mm (the laboratory's stated value (LAB_U_R_MM))" in item.reason
    assert "u(fiducial mark pointing) 0.001 mm (the laboratory's stated value (LAB_U_FIDUCIAL_MM))" in item.reason
    settings.LAB_UNCERTAINTY_EVIDENCE = {row["input"]: "study RS-1 of 2026-05-02"
                                         for row in uncertainty_sources(calibration)}
    missing = next(item for item in readiness(calibration).items if item.key == "inputs_without_evidence")
    assert "LAB_U_R_MM" not in missing.reason and "configuration calibrator.csv" in missing.reason
    lab.record_update(obj=calibration.configuration, fields={"calibrated_on": datetime.date(2026, 1, 10)}, user=None)
    calibration.refresh_from_db()
    assert "inputs_without_evidence" not in {item.key for item in readiness(calibration).items}
    rows = uncertainty_sources(calibration)
    assert {row["evidence"] for row in rows if row["source"].startswith("calibrator")} == {
        "Calibration report MC-2025-17 (2026-01-10)"}


def test_with_the_model_check_passed_only_keeping_the_readings_settles_them():
    """An outside tester's case: a named reading on a passed check was settled by "Issue with the Birge-scaled
    uncertainty", and the certificate then printed a scaling that never happened."""
    from types import SimpleNamespace

    from calibration.models import ModelCheckDecision
    from reports.readiness import decision_settles

    kept = SimpleNamespace(decision=ModelCheckDecision.Decision.ISSUE_KEPT)
    scaled = SimpleNamespace(decision=ModelCheckDecision.Decision.ISSUE_SCALED)
    passed = {"model_check": {"failed": False}, "outliers": [{"plate": 0}]}
    failed = {"model_check": {"failed": True}, "outliers": [{"plate": 0}]}
    assert decision_settles(passed, kept) and not decision_settles(passed, scaled)
    assert decision_settles(failed, scaled) and not decision_settles(failed, kept)
    assert not decision_settles(passed, None)


def test_the_cameras_platen_evidence_names_its_date_and_the_page_draws_the_semi_diagonals(lab_setup, people,
                                                                                          client):
    calibration = new_calibration(lab_setup, user=people["tech"], plates=("1A", "2B"))
    for undated in ("the maker's word", "platen study of 2026-13-45", "none 0000-00-00"):
        with pytest.raises(Exception, match="YYYY-MM-DD"):
            lab.record_update(obj=calibration.camera, fields={"platen_flatness_evidence": undated},
                              user=people["tech"])
    lab.record_update(obj=calibration.camera, fields={"platen_flatness_evidence": "platen study PS-4 of 2026-02-01"},
                      user=people["tech"])
    client.force_login(people["reviewer"])
    page = client.get(calibration.get_absolute_url()).content.decode()
    figure = page.split('id="semi-diagonal-plot"')[1].split("</figure>")[0]
    entries = certified_figures(calibration)["distortion_semi_diagonals"]
    assert "<svg" in figure and all(f"{e['azimuth_deg']:g}°" in figure for e in entries if e["azimuth_deg"] is not None)
