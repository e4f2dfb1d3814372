"""``manage.py reduce``: the tables for a person, and one line per bad input.

Every bad-input case of the issue gets the exit status 2 and exactly one
line ``FILE:LINE: reason`` on stderr, never a traceback.
"""

import json
import subprocess
import sys
from io import StringIO
from pathlib import Path

import pytest
from django.core.management import call_command

ROOT = Path(__file__).resolve().parents[2]
SEED_I_II = (ROOT / "calibration/demo/seed-plate-1A/I-II.csv").read_text()
SEED_CALIBRATOR = (ROOT / "calibration/demo/seed-plate-1A/calibrator.csv").read_text()
# Lines of I-II.csv: 1 header; 2-7 bank I at 45 ... 7.5; 8-13 bank II at 7.5 ... 45.


def edit_line(text: str, number: int, new: str | None) -> str:
    lines = text.splitlines()
    if new is None:
        del lines[number - 1]
    else:
        lines[number - 1] = new
    return "\n".join(lines) + "\n"


def run_reduce(tmp_path, seed_dir, rtables: dict, *extra, calibrator: bytes | None = None):
    """call_command('reduce') on files written to tmp_path; (status, stdout, stderr)."""
    paths = []
    for name, content in rtables.items():
        path = tmp_path / name
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        paths.append(str(path))
    calibrator_path = seed_dir / "calibrator.csv"
    if calibrator is not None:
        calibrator_path = tmp_path / "calibrator.csv"
        calibrator_path.write_bytes(calibrator)
    out, err = StringIO(), StringIO()
    try:
        call_command("reduce", "--calibrator", str(calibrator_path), *paths, *extra, stdout=out, stderr=err)
        status = 0
    except SystemExit as exit_:
        status = exit_.code
    return status, out.getvalue(), err.getvalue()


def with_seed_iii_iv(seed_dir, **files):
    return {**files, "III-IV.csv": (seed_dir / "III-IV.csv").read_bytes()}


BAD_RTABLES = [
    # (case, content of I-II.csv, line, part of the reason)
    ("empty file", b"", 1, "file is empty"),
    ("only blank lines", b"\n\n  \n", 1, "file is empty"),
    ("binary file", b"bank,beta_deg,r_mm\nI,45,\x00\x01\x02\n", 2, "binary data"),
    ("not UTF-8", edit_line(SEED_I_II, 3, "I,37.5,117.234 \xe9").encode("latin-1"), 3, "not UTF-8"),
    ("over 1 MiB", b"bank,beta_deg,r_mm\n" + b"I,45,152.368\n" * 90_000, 1, "larger than 1024 KiB"),
    ("missing column", edit_line(SEED_I_II, 1, "bank,beta_deg"), 1, "missing column 'r_mm'"),
    ("unknown column", edit_line(SEED_I_II, 1, "bank,beta_deg,r_mm,remark"), 1, "unknown column 'remark'"),
    ("repeated column", edit_line(SEED_I_II, 1, "bank,beta_deg,bank"), 1, "column 'bank' appears twice"),
    ("no beta column", edit_line(SEED_I_II, 1, "I,II"), 1, "missing column 'beta_deg'"),
    ("unknown bank", edit_line(SEED_I_II, 9, "V,15,41.121"), 9, "unknown bank 'V'"),
    ("banks not one diameter", SEED_I_II.replace("II,", "III,"), 8,
     "banks I and III are not one diameter of the calibrator (its diameters are I-II, III-IV)"),
    ("only one bank", "bank,beta_deg,r_mm\nI,45,152.368\nI,37.5,117.234\n", 1, "only bank I"),
    ("a third bank", SEED_I_II + "III,45,153.259\n", 14, "a third bank III"),
    ("row repeated", edit_line(SEED_I_II, 4, "I,45,152.368"), 4, "bank I at 45 degrees repeats line 2"),
    ("angle the calibrator lacks", edit_line(SEED_I_II, 6, "I,16,41.023"), 6,
     "no collimator at 16 degrees"),
    ("banks with different angles", edit_line(SEED_I_II, 12, None), 3,
     "bank I has a row at 37.5 degrees but bank II has none"),
    ("not a number", edit_line(SEED_I_II, 7, "I,7.5,abc"), 7, "r_mm 'abc' is not a number"),
    ("number with junk", edit_line(SEED_I_II, 7, "I,7.5,20.1.68"), 7, "r_mm '20.1.68' is not a number"),
    ("negative", edit_line(SEED_I_II, 7, "I,7.5,-20.168"), 7, "r_mm -20.168 is negative"),
    ("zero", edit_line(SEED_I_II, 7, "I,7.5,0"), 7, "r_mm is zero"),
    ("NaN", edit_line(SEED_I_II, 7, "I,7.5,NaN"), 7, "r_mm 'NaN' is NaN"),
    ("infinite", edit_line(SEED_I_II, 7, "I,7.5,inf"), 7, "r_mm 'inf' is infinite"),
    ("empty value", edit_line(SEED_I_II, 7, "I,7.5,"), 7, "expected 3 values"),
    ("beta not a number", edit_line(SEED_I_II, 7, "I,seven,20.168"), 7, "beta_deg 'seven' is not a number"),
    ("beta of 90 or more", edit_line(SEED_I_II, 7, "I,95,20.168"), 7, "beta_deg 95 is not below 90 degrees"),
    ("too few values", edit_line(SEED_I_II, 5, "I,22.5"), 5, "expected 3 values (bank,beta_deg,r_mm), got 2"),
    ("r not increasing", edit_line(SEED_I_II, 9, "II,15,19.5"), 9,
     "r_mm 19.5 at 15 degrees is not greater than r_mm 20.184 at 7.5 degrees (line 8); "
     "r must increase with beta along bank II"),
    ("r in the wrong unit", edit_line(SEED_I_II, 13, "II,45,1536.90"), 13,
     "r_mm 1536.9 of bank II at 45 degrees implies a focal length of 1538.54 mm, "
     "903% from the table's median 153.37 mm"),
    ("malformed quoting", edit_line(SEED_I_II, 4, 'I,"30,88.313'), 4, "malformed CSV"),
]


@pytest.mark.parametrize("case,content,line,reason", BAD_RTABLES, ids=[c[0] for c in BAD_RTABLES])
def test_bad_rtable_gives_one_line_with_file_line_and_reason(tmp_path, seed_dir, case, content, line, reason):
    status, out, err = run_reduce(tmp_path, seed_dir, with_seed_iii_iv(seed_dir, **{"I-II.csv": content}))
    assert status == 2
    assert out == ""
    assert err.count("\n") == 1, err
    assert err.startswith(f"{tmp_path / 'I-II.csv'}:{line}: "), err
    assert reason in err


def test_fewer_than_two_fit_angles(tmp_path, seed_dir):
    files = with_seed_iii_iv(seed_dir, **{"I-II.csv": SEED_I_II})
    status, _, err = run_reduce(tmp_path, seed_dir, files, "--fit-min-deg", "40")
    assert status == 2
    assert err.startswith(f"{tmp_path / 'I-II.csv'}:1: 1 nominal angle(s) at or above the fit minimum of 40 degrees")
    assert "the tipping fit needs at least two" in err


def test_fewer_than_two_fit_angles_in_the_table_itself(tmp_path, seed_dir):
    small = "bank,beta_deg,r_mm\nI,22.5,63.389\nI,15,41.023\nI,7.5,20.168\n" \
            "II,7.5,20.184\nII,15,41.121\nII,22.5,63.633\n"
    other = "bank,beta_deg,r_mm\nIII,22.5,63.585\nIII,15,41.126\nIII,7.5,20.203\n" \
            "IV,7.5,20.204\nIV,15,41.127\nIV,22.5,63.608\n"
    status, _, err = run_reduce(tmp_path, seed_dir, {"I-II.csv": small, "III-IV.csv": other})
    assert status == 2
    assert err.startswith(f"{tmp_path / 'I-II.csv'}:1: 1 nominal angle(s)")


def test_two_files_for_the_same_diameter(tmp_path, seed_dir):
    files = with_seed_iii_iv(seed_dir, **{"I-II.csv": SEED_I_II, "I-II-again.csv": SEED_I_II})
    status, _, err = run_reduce(tmp_path, seed_dir, files)
    assert status == 2
    assert err == f"{tmp_path / 'I-II-again.csv'}:1: a second r-table for diameter I-II (the first is " \
                  f"{tmp_path / 'I-II.csv'})\n"


def test_a_missing_diameter(tmp_path, seed_dir):
    status, _, err = run_reduce(tmp_path, seed_dir, {"I-II.csv": SEED_I_II})
    assert status == 2
    assert err == f"{tmp_path / 'I-II.csv'}: no r-table for diameter III-IV; " \
                  "a plate needs one for each diameter of the calibrator\n"


def test_diameters_with_different_angles(tmp_path, seed_dir):
    iii_iv = edit_line(edit_line((seed_dir / "III-IV.csv").read_text(), 13, None), 2, None)
    i_ii = SEED_I_II
    status, _, err = run_reduce(tmp_path, seed_dir, {"I-II.csv": i_ii, "III-IV.csv": iii_iv})
    assert status == 2
    assert err.startswith(f"{tmp_path / 'III-IV.csv'}:1: nominal angles 7.5, 15, 22.5, 30, 37.5 differ")


def test_a_file_that_does_not_exist(tmp_path, seed_dir):
    out, err = StringIO(), StringIO()
    with pytest.raises(SystemExit) as exit_:
        call_command("reduce", "--calibrator", str(seed_dir / "calibrator.csv"), str(tmp_path / "nope.csv"),
                     stdout=out, stderr=err)
    assert exit_.value.code == 2
    assert err.getvalue() == f"{tmp_path / 'nope.csv'}: no such file\n"


BAD_CALIBRATORS = [
    ("empty", b"", 1, "file is empty"),
    ("missing column", edit_line(SEED_CALIBRATOR, 1, "bank,azimuth_deg,beta_deg"), 1,
     "missing column 'beta_nominal_deg'"),
    ("not a number", edit_line(SEED_CALIBRATOR, 3, "I,135,15,fifteen"), 3, "beta_deg 'fifteen' is not a number"),
    ("azimuth changes within a bank", edit_line(SEED_CALIBRATOR, 4, "I,136,22.5,22.480859"), 4,
     "bank I has azimuth_deg 136 here but 135 on line 2"),
    ("azimuth out of range", edit_line(SEED_CALIBRATOR, 2, "I,400,7.5,7.497428"), 2,
     "azimuth_deg 400 is outside 0 to 360 degrees"),
    ("row repeated", edit_line(SEED_CALIBRATOR, 5, "I,135,22.5,22.480859"), 5,
     "bank I at 22.5 degrees repeats line 4"),
    ("calibrated angle far from nominal", edit_line(SEED_CALIBRATOR, 2, "I,135,7.5,9.5"), 2,
     "beta_deg 9.5 is 2 degrees from its nominal angle 7.5"),
    ("bank without an opposite", SEED_CALIBRATOR.replace("IV,45,", "IV,50,"), 14,
     "bank III (azimuth 225) has no opposite bank at azimuth 45"),
    ("one diameter only", "\n".join(SEED_CALIBRATOR.splitlines()[:13]) + "\n", 1,
     "only one diameter (I-II); the tipping of a plate needs two diameters"),
    ("header only", "bank,azimuth_deg,beta_nominal_deg,beta_deg\n", 1, "no collimators"),
]


@pytest.mark.parametrize("case,content,line,reason", BAD_CALIBRATORS, ids=[c[0] for c in BAD_CALIBRATORS])
def test_bad_calibrator_gives_one_line_with_file_line_and_reason(tmp_path, seed_dir, case, content, line, reason):
    content = content if isinstance(content, bytes) else content.encode()
    status, out, err = run_reduce(tmp_path, seed_dir, {"I-II.csv": SEED_I_II}, calibrator=content)
    assert status == 2
    assert err.count("\n") == 1, err
    assert err.startswith(f"{tmp_path / 'calibrator.csv'}:{line}: "), err
    assert reason in err


def test_text_output_has_both_tables_and_the_summary(seed_dir):
    out = StringIO()
    call_command("reduce", "--calibrator", str(seed_dir / "calibrator.csv"),
                 str(seed_dir / "I-II.csv"), str(seed_dir / "III-IV.csv"), stdout=out)
    text = out.getvalue()
    assert text.count("Table 5.") == 2 and text.count("Table 8.") == 2
    assert "          45*    -0.8288     0.4852     0.6570     0.6584" in text
    assert "          15     -0.0391" in text  # 15 degrees is not a fit angle: no mark
    assert "CFL                              153.2923 mm" in text
    assert "epsilon                            0.2549 deg  (15.29 minutes)" in text
    assert "point of symmetry (x, y)       (-0.5276, 0.4325) mm" in text


def test_least_squares_and_orientation_options_reach_the_reduction(seed_dir):
    out = StringIO()
    call_command("reduce", "--calibrator", str(seed_dir / "calibrator.csv"), "--cfl", "least-squares",
                 "--orientation", "180", "--fit-min-deg", "30", "--json",
                 str(seed_dir / "I-II.csv"), str(seed_dir / "III-IV.csv"), stdout=out)
    doc = json.loads(out.getvalue())
    assert (doc["cfl_criterion"], doc["orientation_deg"], doc["fit_min_deg"]) == ("least-squares", 180.0, 30.0)
    assert doc["tipping"]["center_image_mm"]["x"] < 0


def test_the_real_command_line_exits_2_without_a_traceback(tmp_path, seed_dir):
    bad = tmp_path / "I-II.csv"
    bad.write_text(edit_line(SEED_I_II, 7, "I,7.5,abc"))
    done = subprocess.run(
        [sys.executable, "manage.py", "reduce", "--calibrator", str(seed_dir / "calibrator.csv"),
         str(bad), str(seed_dir / "III-IV.csv")],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 2
    assert done.stdout == ""
    assert done.stderr == f"{bad}:7: r_mm 'abc' is not a number\n"


def test_the_real_command_line_prints_json(seed_dir):
    done = subprocess.run(
        [sys.executable, "manage.py", "reduce", "--calibrator", str(seed_dir / "calibrator.csv"),
         str(seed_dir / "I-II.csv"), str(seed_dir / "III-IV.csv"), "--json"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["cfl_mm"] == pytest.approx(153.292, abs=0.0005)
