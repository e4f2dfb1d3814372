"""A reading gone wrong is named where a person works (#30, 3): the readiness list blocks and names the file,
line, bank and angle, the plate page says it, a reviewer's decision to keep it lets the calibration go on and
the certificate says it was kept, and a corrected r-table clears it. The camera's recorded platen flatness
reaches the budget as one dome common to every plate (#30, 1)."""

import subprocess

import pytest

from calibration import services as lab
from calibration import storage
from calibration.certification import certified_figures, uncertainty_sources
from calibration.readiness import readiness
from calibration.selectors import active_rtables
from reports import services as workflow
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
