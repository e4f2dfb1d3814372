"""Fiducial files and the fiducial frame: the reader, the frame from the marks alone, and the PPA
and point of symmetry in fiducial coordinates from the adjustment, against the exact forward model."""

import io
import math

import numpy as np
import openpyxl
import pytest

from calibration.reduction import FiducialError, adjust_calibration, is_fiducial_file, read_fiducials
from calibration.reduction.adjustment import fiducial_marks
from calibration.reduction.fiducials import check_marks
from tests.reduction.forward_model import (
    FIDUCIAL_MARKS_MM,
    SQUARENESS_DEG,
    CalibrationSetup,
    fiducial_file,
    polynomial_lens,
    true_ppa_in_fiducial_frame,
)

LENS = polynomial_lens(4e-4, -3e-4, 2e-5)
SYMMETRY = (0.012, -0.007)


def csv_text(fiducials) -> bytes:
    return ("point,x_mm,y_mm\n" + "".join(f"{n},{x!r},{y!r}\n" for n, x, y, _ in fiducials.points)).encode()


def camera(deviation_deg=0.005):
    return CalibrationSetup(153.0, LENS, tip_deg=15.5 / 60, tip_azimuth_deg=320.0, deviation_deg=deviation_deg,
                            deviation_azimuth_deg=40.0)


def test_the_reader_reads_csv_semicolons_and_xlsx():
    setup = camera()
    made = fiducial_file(setup, 0.0, symmetry_mm=SYMMETRY, placement_deg=12.0, shift_mm=(140.0, 150.0))
    read = read_fiducials(csv_text(made), name="1A-fiducials.csv")
    assert [p[:3] for p in read.points] == [p[:3] for p in made.points]
    assert list(read.coordinates()) == ["A", "B", "C", "D", "1", "2", "3", "4", "central"]
    semicolons = csv_text(made).decode().replace(",", ";").replace(".", ",")
    semicolons = semicolons.replace("point;x_mm;y_mm", "POINT;Y_MM;X_MM")
    swapped = read_fiducials(semicolons.encode(), name="f.csv")  # the header names the columns: y first here
    assert swapped.coordinates()["A"] == pytest.approx(made.coordinates()["A"][::-1])

    workbook = openpyxl.Workbook()
    sheet = workbook.active
    sheet.append(["point", "x_mm", "y_mm"])
    for name, x, y, _ in made.points:
        sheet.append([int(name) if name.isdigit() else name, x, y])
    data = io.BytesIO()
    workbook.save(data)
    from_xlsx = read_fiducials(data.getvalue(), name="f.xlsx")
    assert [p[0] for p in from_xlsx.points] == [p[0] for p in made.points]
    np.testing.assert_allclose([p[1:3] for p in from_xlsx.points], [p[1:3] for p in made.points], atol=1e-12)
    assert is_fiducial_file(data.getvalue()) and is_fiducial_file(csv_text(made))
    assert not is_fiducial_file(b"bank,beta_deg,r_mm\nI,7.5,20.1\n") and not is_fiducial_file(b"\x00\x01")


@pytest.mark.parametrize(("text", "line", "reason"), [
    ("point,x_mm\nA,1\n", 1, "missing column 'y_mm'"),
    ("point,x_mm,y_mm\nA,1,0\nB,-1,0\nC,0,1\nD,0,-1\nE,5,5\n", 6, "unknown point 'E'"),
    ("point,x_mm,y_mm\nA,1,0\nB,-1,0\nC,0,1\nA,0,-1\n", 5, "point A repeats line 2"),
    ("point,x_mm,y_mm\nA,1,0\nB,-1,0\nC,0,1\n", 1, "missing the collimation mark D"),
    ("point,x_mm,y_mm\nA,1,0\nB,1,0\nC,0,1\nD,0,-1\n", 3, "marks A and B are at the same point"),
    ("point,x_mm,y_mm\nA,100,0\nB,-100,0\nC,200,0.1\nD,-200,0.1\n", 5, "lines A-B and C-D are parallel"),
    ("point,x_mm,y_mm\nA,1e200,0\nB,-100,0\nC,0,100\nD,0,-100\n", 2, "lies beyond ±1000 mm"),
    ("point,x_mm,y_mm\nA,0.0001,0\nB,-0.0001,0\nC,0,0.0001\nD,0,-0.0001\n", 3,
     "marks A and B are 0.0002 mm apart, less than 10 mm"),  # a 0.2 um frame: a typo, or another unit
    ("point,x_mm,y_mm\nA,100,0\nB,-100,0\nC,10,100\nD,-10,-100\n", 5, "cross at 84.29 degrees"),
    ("point,x_mm,y_mm\nA,100,0\nB,-100,0\nC,0,100\nD,0,-100\ncentral,7,0\n", 6, "7.0 mm from the fiducial centre"),
    ("point,x_mm,y_mm\nA,1,zero\n", 2, "y_mm 'zero' is not a number"),
    ("point,x_mm,y_mm\n", 1, "no points"),
])
def test_bad_fiducial_files_name_the_line_and_the_reason(text, line, reason):
    with pytest.raises(FiducialError) as raised:
        read_fiducials(text.encode(), name="fid.csv")
    assert raised.value.source == "fid.csv" and raised.value.line == line
    assert reason in raised.value.reason


@pytest.mark.parametrize(("placement_deg", "mirrored"), [(0.0, False), (37.0, False), (200.0, True)])
def test_the_frame_is_the_marks_own_wherever_the_plate_lies(placement_deg, mirrored):
    made = fiducial_file(camera(), 0.0, symmetry_mm=SYMMETRY, placement_deg=placement_deg,
                         shift_mm=(120.0, -40.0), mirrored=mirrored)
    frame = check_marks(made)
    for name, truth in FIDUCIAL_MARKS_MM.items():
        np.testing.assert_allclose(frame.to_frame(made.coordinates()[name]), truth, atol=1e-10)
    assert frame.angle_between_lines_deg == pytest.approx(SQUARENESS_DEG, abs=1e-10)


@pytest.mark.parametrize("tip_deg", [15.5 / 60, 1.0])
def test_noise_free_ppa_and_point_of_symmetry_in_fiducial_coordinates(seed_calibrator, tip_deg):
    setup = CalibrationSetup(153.0, LENS, tip_deg=tip_deg, tip_azimuth_deg=320.0, deviation_deg=0.005,
                             deviation_azimuth_deg=40.0)
    pointing = {0.0: (0.002, -0.001), 180.0: (-0.001, 0.003)}
    plates = [(omega, setup.expose(seed_calibrator, omega, pointing_mm=pointing[omega])) for omega in pointing]
    fiducials = [fiducial_file(setup, 0.0, symmetry_mm=SYMMETRY, placement_deg=3.0, shift_mm=(150, 140),
                               pointing_mm=pointing[0.0]),
                 fiducial_file(setup, 180.0, symmetry_mm=SYMMETRY, placement_deg=181.0, shift_mm=(160, 130),
                               mirrored=True, pointing_mm=pointing[180.0])]
    document = adjust_calibration(seed_calibrator, plates, fiducials=fiducials, u_center_mm=0.005).to_dict()
    found = document["fiducials"]
    ppa = true_ppa_in_fiducial_frame(setup, SYMMETRY)
    # the pseudo-observations of the pointing pull a little, as for the point of symmetry itself
    for key, truth in (("ppa_mm", ppa), ("point_of_symmetry_mm", SYMMETRY)):
        assert [found[key][axis]["value"] for axis in "xy"] == pytest.approx(truth, abs=0.0003)
    assert found["angle_between_lines_deg"]["value"] == pytest.approx(SQUARENESS_DEG, abs=1e-9)
    marks = {mark["name"]: (mark["x_mm"], mark["y_mm"]) for mark in found["marks"]}
    for name, truth in FIDUCIAL_MARKS_MM.items():
        assert marks[name] == pytest.approx(truth, abs=1e-9)
    distances = {(d["from"], d["to"]): d["mm"] for d in found["distances"]}
    assert distances["A", "B"] == pytest.approx(226.0, abs=1e-9)
    assert distances["C", "D"] == pytest.approx(225.998, abs=1e-9)
    assert found["ppa_separate_from_symmetry"] and len(found["plates"]) == 2


def test_exact_without_pointing_errors_and_the_certified_offset_agrees(seed_calibrator):
    setup = camera()
    plates = [(omega, setup.expose(seed_calibrator, omega)) for omega in (0.0, 180.0)]
    fiducials = [fiducial_file(setup, omega, symmetry_mm=SYMMETRY, placement_deg=omega + 5.0) for omega in (0.0, 180.0)]
    document = adjust_calibration(seed_calibrator, plates, fiducials=fiducials).to_dict()
    found = document["fiducials"]
    ppa = [found["ppa_mm"][axis]["value"] for axis in "xy"]
    symmetry = [found["point_of_symmetry_mm"][axis]["value"] for axis in "xy"]
    assert ppa == pytest.approx(true_ppa_in_fiducial_frame(setup, SYMMETRY), abs=1e-9)
    assert symmetry == pytest.approx(SYMMETRY, abs=1e-9)
    # the point of symmetry relative to the PPA, as certified, is the difference of the two
    relative = [document["point_of_symmetry_mm"][axis]["value"] for axis in "xy"]
    assert relative == pytest.approx(np.subtract(symmetry, ppa), abs=1e-9)


# T alone stands for R_P R_T with one orientation: exact without a deviation; with one of 0.01 degree the
# two tips' composition has a twist about the axis (about e p / 2) that T cannot hold, 0.2 um at the point.
@pytest.mark.parametrize(("deviation_deg", "tolerance_mm"), [(0.0, 1e-8), (0.01, 5e-7)])
def test_one_orientation_determines_the_point_of_symmetry_not_the_ppa(seed_calibrator, deviation_deg, tolerance_mm):
    """With one orientation the camera's deviation is not told from the set-up's tip: the PPA is "not
    determined" (it lay f tan p from the point of symmetry, 27 um at 0.01 degree, where a 5 um U was once
    printed), and the point of symmetry is given in the fiducial frame."""
    setup = camera(deviation_deg=deviation_deg)
    plates = [(0.0, setup.expose(seed_calibrator, 0.0))]
    document = adjust_calibration(seed_calibrator, plates,
                                  fiducials=[fiducial_file(setup, 0.0, symmetry_mm=SYMMETRY)]).to_dict()
    found = document["fiducials"]
    assert found["ppa_mm"] is None and not found["ppa_determined"] and "not determined" in found["ppa_statement"]
    assert [found["point_of_symmetry_mm"][axis]["value"] for axis in "xy"] == pytest.approx(SYMMETRY,
                                                                                           abs=tolerance_mm)
    assert found["point_of_symmetry_mm"]["region_95"]["semi_axes_mm"][0] > 0
    assert found["plates"][0]["ppa_mm"] is None


def test_plates_without_fiducial_files(seed_calibrator):
    setup = camera()
    plates = [(omega, setup.expose(seed_calibrator, omega)) for omega in (0.0, 180.0)]
    assert adjust_calibration(seed_calibrator, plates).to_dict()["fiducials"] is None
    no_central = fiducial_file(setup, 0.0, symmetry_mm=SYMMETRY, central=False)
    found = adjust_calibration(seed_calibrator, plates, fiducials=[no_central, None]).to_dict()["fiducials"]
    assert found["ppa_mm"] is None and found["point_of_symmetry_mm"] is None and found["plates_used"] == 1
    assert found["angle_between_lines_deg"]["value"] == pytest.approx(SQUARENESS_DEG, abs=1e-9)
    with pytest.raises(ValueError, match="one per plate"):
        adjust_calibration(seed_calibrator, plates, fiducials=[no_central])


def test_the_marks_uncertainty_reaches_the_angle(seed_calibrator):
    """u(angle) of one plate from four marks pointed with u: about u sqrt(1/|AB|^2 + 1/|CD|^2) sqrt(2) rad."""
    setup = camera()
    plates = [(0.0, setup.expose(seed_calibrator, 0.0))]
    made = fiducial_file(setup, 0.0, symmetry_mm=SYMMETRY)
    found = adjust_calibration(seed_calibrator, plates, fiducials=[made], u_fiducial_mm=0.002).to_dict()["fiducials"]
    expected = math.degrees(0.002 * math.sqrt(2 / 226.0**2 + 2 / 226.0**2))
    assert found["angle_between_lines_deg"]["standard_uncertainty"] == pytest.approx(expected, rel=0.01)


def test_95_percent_intervals_of_the_marks_figures_cover_the_truth(seed_calibrator):
    """The frame's own figures (the angle between the lines, every mark in the frame, the distances), from
    two plates laid anywhere on the comparator, either side up, each mark pointed with u and the comparator's
    scale off by a 5 ppm draw: over 4,000 simulated pairs their 95 % intervals hold the truth 94 to 96 % of
    the time (3.4 binomial standard deviations each side)."""
    rng = np.random.default_rng(21)
    setup = camera()
    truth = {"angle": SQUARENESS_DEG, "A x": FIDUCIAL_MARKS_MM["A"][0], "C y": FIDUCIAL_MARKS_MM["C"][1],
             "1 y": FIDUCIAL_MARKS_MM["1"][1], "C x": FIDUCIAL_MARKS_MM["C"][0],
             "A-B": FIDUCIAL_MARKS_MM["A"][0] - FIDUCIAL_MARKS_MM["B"][0],
             "1-2": float(np.hypot(*np.subtract(FIDUCIAL_MARKS_MM["1"], FIDUCIAL_MARKS_MM["2"])))}
    covered = {name: [] for name in truth}
    for _ in range(4000):
        scale = rng.normal(0.0, 5e-6)
        files = [fiducial_file(setup, omega, symmetry_mm=SYMMETRY, placement_deg=rng.uniform(0, 360),
                               shift_mm=rng.uniform(100, 200, 2), mirrored=bool(rng.integers(2)), noise_mm=0.001,
                               rng=rng, scale=scale) for omega in (0.0, 180.0)]
        found = fiducial_marks(files, u_fiducial_mm=0.001, scale_ppm=5.0)
        marks = {mark["name"]: mark for mark in found["marks"]}
        distances = {(d["from"], d["to"]): d["quantity"] for d in found["distances"]}
        figures = {"angle": found["angle_between_lines_deg"], "A x": marks["A"]["x"], "C y": marks["C"]["y"],
                   "1 y": marks["1"]["y"], "C x": marks["C"]["x"], "A-B": distances[("A", "B")],
                   "1-2": distances.get(("1", "2")) or distances[("2", "1")]}
        for name, q in figures.items():
            assert q["effective_dof"] is None and q["coverage_factor"] == pytest.approx(1.959964, abs=1e-6)
            covered[name].append(abs(q["value"] - truth[name]) <= q["expanded_uncertainty"])
    for name, hits in covered.items():
        assert 0.94 <= np.mean(hits) <= 0.96, (name, np.mean(hits))
