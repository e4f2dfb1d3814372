"""``manage.py certify``: the adjustment of all plates from files, tables or JSON, one line per bad input."""

import hashlib
import json
import re
from io import StringIO
from pathlib import Path

import pytest
from django.core.management import call_command


def run_certify(*args):
    out, err = StringIO(), StringIO()
    try:
        call_command("certify", *args, stdout=out, stderr=err)
        status = 0
    except SystemExit as exit_:
        status = exit_.code
    return status, out.getvalue(), err.getvalue()


SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"


def plate_args(seed_dir, *orientations):
    """The seed plates on the command line: 1A at 0 degrees, 2B (its own folder) at 180."""
    args = ["--calibrator", str(seed_dir / "calibrator.csv")]
    for orientation in orientations:
        folder = seed_dir.parent / "seed-plate-2B" if orientation == "180" else seed_dir
        args += ["--plate", orientation, str(folder / "I-II.csv"), str(folder / "III-IV.csv")]
    return args


def test_json_document_of_two_plates(seed_dir, seed_calibrator, seed_plates):
    from calibration.reduction import adjust_calibration

    status, out, err = run_certify(*plate_args(seed_dir, "0", "180"), "--json")
    assert status == 0 and err == ""
    document = json.loads(out)
    expected = adjust_calibration(seed_calibrator, seed_plates)
    assert document["cfl_mm"]["value"] == pytest.approx(expected.cfl_mm.value, abs=1e-12)
    assert document["inputs"]["u_r_mm"] == 0.002
    assert document["point_of_symmetry_mm"]["x"]["standard_uncertainty"] > 0
    assert [p["orientation_deg"] for p in document["plates"]] == [0.0, 180.0]


# The paper's plates as ../shared/data holds them (SHA-256): the repository's copies are those bytes.
SEED_DIGESTS = {
    "seed-plate-1A/I-II.csv": "b89ceaa3a9bc187151bc827989c95c019272f59b9cd9168a151a519b2dfb9fc8",
    "seed-plate-1A/III-IV.csv": "01632c785f58ec657223a3e0d8b063d3b623df427ee7cf32b22b0dbe2cdada46",
    "seed-plate-1A/calibrator.csv": "cf4dc61d24d7c3ac887be437910bca37f6b2f15699a065bfac3ae376936a367a",
    "seed-plate-2B/I-II.csv": "3a0c8901be16b1b3e9b2f0c57ecd2dbb633ecac28dc741bdbce17df1a12e7bba",
    "seed-plate-2B/III-IV.csv": "a545ee5499d3f929589e214685f5e016705b36203db04727cc54c48bc317658a",
    "seed-plate-2B/calibrator.csv": "cf4dc61d24d7c3ac887be437910bca37f6b2f15699a065bfac3ae376936a367a",
}


def test_the_repository_copies_of_the_seed_plates_are_the_papers(seed_dir):
    """The copies the product ships are the shared data's bytes (checked against ../shared/data itself
    where it stands beside the repository, as on the developers' and CI's machines)."""
    for name, digest in SEED_DIGESTS.items():
        copy = (seed_dir.parent / name).read_bytes()
        assert hashlib.sha256(copy).hexdigest() == digest, name
        if SHARED.is_dir():
            assert copy == (SHARED / name).read_bytes(), name


def test_the_seed_plates_at_the_defaults_meet_the_issue(seed_dir):
    """``certify`` on 1A (0) + 2B (180) at the defaults: sigma0 1.0-2.5, CFL 153.280-153.290, the point of
    symmetry (-0.0024, -0.0128) +- 0.004 mm, the tip 0.256 +- 0.003 degrees, k and nu on every quantity."""
    status, out, err = run_certify(*plate_args(seed_dir, "0", "180"), "--json")
    document = json.loads(out)
    assert 1.0 <= document["model_check"]["sigma0"] <= 2.5
    assert 153.280 <= document["cfl_mm"]["value"] <= 153.290
    pos = document["point_of_symmetry_mm"]
    assert abs(pos["x"]["value"] + 0.0024) <= 0.004 and abs(pos["y"]["value"] + 0.0128) <= 0.004
    assert abs(document["tipping"]["epsilon_deg"]["value"] - 0.256) <= 0.003
    assert "region_95" in pos and {"coverage_factor", "effective_dof"} <= set(document["cfl_mm"])
    status, out, _ = run_certify(*plate_args(seed_dir, "0", "180"), "--scale-ppm", "1", "--flatness-mm", "0.002",
                                 "--u-tip-repeat-deg", "0.0006", "--temperature-c", "22", "--u-temperature-c", "0.5",
                                 "--expansion-ppm-per-k", "-2", "--decentring-mm", "0.002", "--json")
    inputs = json.loads(out)["inputs"]
    assert status == 0 and inputs["u_tip_repeat_deg"] == 0.0006 and inputs["temperature_c"] == 22.0
    assert inputs["expansion_ppm_per_k"] == -2.0 and inputs["decentring_mm"] == 0.002


def test_a_plates_fiducial_file_is_recognised_by_its_header(seed_dir):
    from tests.factories import FIDUCIALS

    args = ["--calibrator", str(seed_dir / "calibrator.csv")]
    for orientation, label in (("0", "1A"), ("180", "2B")):
        folder = seed_dir.parent / f"seed-plate-{label}"
        args += ["--plate", orientation, str(folder / "I-II.csv"), str(FIDUCIALS / f"{label}-fiducials.csv"),
                 str(folder / "III-IV.csv")]
    status, out, err = run_certify(*args, "--json")
    assert status == 0 and err == ""
    fiducials = json.loads(out)["fiducials"]
    assert fiducials["plates_used"] == 2
    # the demo's files place the point of symmetry at (+0.004, -0.003) mm (calibration/demo/fiducials)
    assert [fiducials["point_of_symmetry_mm"][axis]["value"] for axis in "xy"] == pytest.approx([0.004, -0.003],
                                                                                               abs=0.0003)
    status, out, _ = run_certify(*args)
    assert status == 0 and "Fiducials (2 plate(s)" in out and "PPA x, fiducial frame" in out
    twice = args[:4] + [str(FIDUCIALS / "1A-fiducials.csv"), str(FIDUCIALS / "2B-fiducials.csv")]
    status, _, err = run_certify(*twice)
    assert status == 2 and "a second fiducial file for one plate" in err


def test_tables_for_a_person(seed_dir):
    status, out, _ = run_certify(*plate_args(seed_dir, "0"), "--cfl", "least-squares")
    assert status == 0
    assert "CFL criterion least-squares, 1 plate(s)" in out
    assert re.search(r"calibrated focal length \(CFL\)\s+153\.3\d{3} mm", out)
    assert "not determined: the plates span one orientation" in out
    assert "Uncertainty budget" in out and "calibrated collimator angles (common to every plate)" in out
    assert "Model check: sigma0" in out and "FAILED" in out
    assert "F test of nested models" in out and "Type A from the plates" in out


@pytest.mark.parametrize(("args", "message"), [
    (["--plate", "x", "{seed}/I-II.csv"], "certify: --plate takes the orientation in degrees first"),
    (["--plate", "0", "{seed}/I-II.csv"], "I-II.csv: no r-table for diameter III-IV"),
    (["--plate", "0", "{seed}/I-II.csv", "{seed}/III-IV.csv", "--u-r-mm", "0"],
     "certify: u_r_mm must be at least 1e-6 mm"),
    (["--plate", "0", "{seed}/I-II.csv", "{seed}/III-IV.csv", "--decentring-mm", "1e300"],
     "certify: decentring_mm must be at most 1"),
    (["--plate", "0", "{seed}/missing.csv", "{seed}/III-IV.csv"], "missing.csv"),
])
def test_bad_input_is_one_line_and_status_2(seed_dir, args, message):
    args = [a.format(seed=seed_dir) for a in args]
    status, out, err = run_certify("--calibrator", str(seed_dir / "calibrator.csv"), *args)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err


def test_an_option_that_is_not_a_number_is_one_line_on_the_command_line(seed_dir):
    """An outside tester's case: ``--u-r-mm nan`` printed argparse's 14 lines of usage."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, str(root / "manage.py"), "certify", "--calibrator",
                           str(seed_dir / "calibrator.csv"), "--plate", "0", str(seed_dir / "I-II.csv"),
                           str(seed_dir / "III-IV.csv"), "--u-r-mm", "nan"], capture_output=True, text=True)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.strip().splitlines() == ["certify: argument --u-r-mm: 'nan' is not a finite number"]


def test_text_states_each_plate_alone_the_spread_the_blunder_test_and_the_common_dome(seed_dir):
    """#30: each plate adjusted alone with E_n, Cochran's Q and the spread budgeted, the blunder test's verdict,
    the CFL by the other criterion, and the dome common to every plate as its own budget line."""
    status, out, err = run_certify(*plate_args(seed_dir, "0", "180"), "--platen-flatness-mm", "0.003")
    assert status == 0 and err == ""
    rows = [line.split() for line in out.splitlines() if re.match(r"\s+(0|180) deg\s+153\.", line)]
    assert [(row[0], row[2], row[4]) for row in rows] == [("0", "153.2884", "+1.60"), ("180", "153.2823", "-1.59")]
    assert "Cochran's Q on the CFL 10.18, p = 0.0014 (level 0.01): their spread is budgeted" in out
    assert "Blunder test (tau (Pope)" in out and "nothing named; the largest is" in out
    common = next(line for line in out.splitlines() if "common to every plate)" in line and "platen" in line)
    assert common.split()[-5:-3] == ["0.003", "mm"] and float(common.split()[-3]) > 0.002
    document = json.loads(run_certify(*plate_args(seed_dir, "0", "180"), "--json")[1])
    other = document["cfl_other_criterion"]
    assert other["criterion"] == "least-squares" and other["difference_mm"] == pytest.approx(0.0327, abs=0.0002)
