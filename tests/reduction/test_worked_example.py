"""Plate 1A reproduces every figure of the worked example in docs/METHOD.md.

METHOD.md gives its figures to 0.001 mm and 0.0001 degree, unrounded
intermediates; a correct reduction is within half a unit of the last digit.
"""

import json
from io import StringIO

import pytest
from django.core.management import call_command

from calibration.reduction import reduce_plate

MM = 0.0005 + 1e-12
DEG = 0.0001 + 1e-12

DIAMETERS = {
    "I-II": {"efl": 153.368, "c": {45: 0.658, 37.5: 0.676, 30: 0.690, 22.5: 0.692}, "c_mean": 0.679,
             "epsilon_deg": 0.2536, "efl_corrected": 153.365, "cfl": 153.309},
    "III-IV": {"efl": 153.359, "c": {45: 0.057, 37.5: 0.060, 30: 0.057, 22.5: 0.095}, "c_mean": 0.067,
               "epsilon_deg": 0.0251, "efl_corrected": 153.356, "cfl": 153.276},
}
TABLE8_I_II_SIDE_I = {  # beta: (column 3, column 4, column 7)
    45: (-0.151, -0.172, -0.114), 37.5: (0.071, 0.069, 0.114), 30: (0.075, 0.078, 0.112),
    22.5: (0.038, 0.040, 0.065), 15: (0.010, 0.010, 0.026), 7.5: (-0.005, 0.000, 0.008),
}
PLATE_DISTORTION = {7.5: 0.009, 15: 0.029, 22.5: 0.065, 30: 0.110, 37.5: 0.106, 45: -0.110}


def check_worked_example(doc: dict):
    by_name = {"-".join(d["banks"]): d for d in doc["diameters"]}
    assert list(by_name) == ["I-II", "III-IV"]
    for name, want in DIAMETERS.items():
        got = by_name[name]
        assert got["efl_mm"] == pytest.approx(want["efl"], abs=MM)
        rows = {row["beta_deg"]: row for row in got["rows"]}
        for beta, c in want["c"].items():
            assert rows[beta]["f_tan_epsilon_mm"] == pytest.approx(c, abs=MM), (name, beta)
            assert rows[beta]["used"]
        assert not rows[15]["used"] and not rows[7.5]["used"]
        assert got["f_tan_epsilon_mm"] == pytest.approx(want["c_mean"], abs=MM)
        assert got["epsilon_deg"] == pytest.approx(want["epsilon_deg"], abs=DEG)
        assert got["efl_corrected_mm"] == pytest.approx(want["efl_corrected"], abs=MM)
        assert got["cfl_mm"] == pytest.approx(want["cfl"], abs=MM)

    table8 = by_name["I-II"]["table8"]
    side_i = {row["beta_deg"]: row for row in table8 if row["bank"] == "I"}
    for beta, (col3, col4, col7) in TABLE8_I_II_SIDE_I.items():
        assert side_i[beta]["compensated_mm"] == pytest.approx(col3, abs=MM), beta
        assert side_i[beta]["averaged_mm"] == pytest.approx(col4, abs=MM), beta
        assert side_i[beta]["cfl_distortion_mm"] == pytest.approx(col7, abs=MM), beta
    assert by_name["I-II"]["delta_f_mm"] == pytest.approx(0.058, abs=MM)

    tipping = doc["tipping"]
    assert tipping["f_tan_epsilon_mm"] == pytest.approx(0.682, abs=MM)
    assert tipping["epsilon_deg"] == pytest.approx(0.2549, abs=DEG)
    assert tipping["epsilon_deg"] * 60 == pytest.approx(15.3, abs=0.05)
    # d = (0.528, -0.433): 0.528 toward A (+x) and 0.433 toward D (-y), quadrant AOD
    assert tipping["center_image_mm"]["x"] == pytest.approx(0.528, abs=MM)
    assert tipping["center_image_mm"]["y"] == pytest.approx(-0.433, abs=MM)
    assert doc["point_of_symmetry_mm"]["x"] == pytest.approx(-0.528, abs=MM)
    assert doc["point_of_symmetry_mm"]["y"] == pytest.approx(0.433, abs=MM)
    assert 270 < tipping["azimuth_deg"] < 360

    assert doc["efl_mm"] == pytest.approx(153.364, abs=MM)
    assert doc["cfl_mm"] == pytest.approx(153.292, abs=MM)
    distortion = {p["beta_deg"]: p["mm"] for p in doc["distortion"]}
    assert sorted(distortion) == sorted(PLATE_DISTORTION)
    for beta, mm in PLATE_DISTORTION.items():
        assert distortion[beta] == pytest.approx(mm, abs=MM), beta


def test_plate_1A_reproduces_the_worked_example(seed_calibrator, seed_rtables):
    result = reduce_plate(seed_calibrator, seed_rtables)
    check_worked_example(result.to_dict())


def test_plate_1A_through_manage_py_reduce_json(seed_dir):
    out = StringIO()
    call_command(
        "reduce", "--calibrator", str(seed_dir / "calibrator.csv"),
        str(seed_dir / "III-IV.csv"), str(seed_dir / "I-II.csv"), "--json", stdout=out,
    )
    doc = json.loads(out.getvalue())
    assert (doc["orientation_deg"], doc["fit_min_deg"], doc["cfl_criterion"]) == (0.0, 20.0, "balanced")
    check_worked_example(doc)


def test_balanced_cfl_equalises_the_largest_positive_and_negative_distortion(seed_calibrator, seed_rtables):
    result = reduce_plate(seed_calibrator, seed_rtables)
    for curve in [result.distortion_mm] + [d.averaged_mm + d.delta_f_mm * d.t for d in result.diameters]:
        assert curve.max() == pytest.approx(-curve.min(), abs=1e-12)


def test_least_squares_cfl_minimises_the_sum_of_squares(seed_calibrator, seed_rtables):
    result = reduce_plate(seed_calibrator, seed_rtables, cfl_criterion="least-squares")
    balanced = reduce_plate(seed_calibrator, seed_rtables)
    assert result.cfl_criterion == "least-squares"
    # The EFL and the tipping do not depend on the criterion; the CFL does.
    assert result.efl_mm == pytest.approx(balanced.efl_mm, abs=1e-12)
    assert result.f_tan_epsilon_mm == pytest.approx(balanced.f_tan_epsilon_mm, abs=1e-12)
    assert abs(result.cfl_mm - balanced.cfl_mm) > 0.01

    def sum_of_squares(shift):
        return float(((result.averaged_mm + shift * result.t[-1]) ** 2).sum())

    best = sum_of_squares(result.delta_f_mm)
    for step in (-1e-4, 1e-4):
        assert sum_of_squares(result.delta_f_mm + step) > best


def test_table8_columns_add_up(seed_calibrator, seed_rtables):
    for diameter in reduce_plate(seed_calibrator, seed_rtables).to_dict()["diameters"]:
        rows = diameter["table8"]
        assert len(rows) == 12
        for row in rows:
            assert row["compensated_mm"] == pytest.approx(row["measured_mm"] + row["tipping_mm"], abs=1e-12)
            assert row["departure_mm"] == pytest.approx(row["compensated_mm"] - row["averaged_mm"], abs=1e-12)
            assert row["cfl_distortion_mm"] == pytest.approx(row["averaged_mm"] + row["cfl_shift_mm"], abs=1e-12)
        # departures of the two sides at one angle are opposite
        by_angle = {}
        for row in rows:
            by_angle.setdefault(row["beta_deg"], []).append(row["departure_mm"])
        for pair in by_angle.values():
            assert sum(pair) == pytest.approx(0.0, abs=1e-12)


def test_orientation_180_turns_the_displacement_in_the_fiducial_frame(seed_calibrator, seed_rtables):
    turned = reduce_plate(seed_calibrator, seed_rtables, orientation_deg=180.0)
    plain = reduce_plate(seed_calibrator, seed_rtables)
    assert turned.center_image_mm[0] == pytest.approx(-plain.center_image_mm[0], abs=1e-12)
    assert turned.center_image_mm[1] == pytest.approx(-plain.center_image_mm[1], abs=1e-12)
    assert turned.cfl_mm == pytest.approx(plain.cfl_mm, abs=1e-12)


def test_fit_min_deg_chooses_the_fit_angles(seed_calibrator, seed_rtables):
    result = reduce_plate(seed_calibrator, seed_rtables, fit_min_deg=30.0)
    i_ii = result.diameters[0]
    assert i_ii.used.tolist() == [False, False, False, True, True, True]
    assert i_ii.f_tan_epsilon_mm == pytest.approx((0.6584 + 0.6756 + 0.6898) / 3, abs=2e-4)


def test_result_document_is_json_and_unrounded(seed_calibrator, seed_rtables):
    doc = reduce_plate(seed_calibrator, seed_rtables).to_dict()
    assert json.loads(json.dumps(doc)) == doc
    assert doc["cfl_mm"] != round(doc["cfl_mm"], 6)
