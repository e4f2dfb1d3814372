"""Services: what is stored, that a rejection stores nothing, and that records stay."""

import hashlib

import pytest

from calibration import services
from calibration.models import Measurement, Reduction, RTable
from tests.conftest import lab_row_counts as counts


def test_configuration_keeps_the_file_as_received_and_its_collimators(configuration, seed_dir):
    content = (seed_dir / "calibrator.csv").read_bytes()
    assert bytes(configuration.content) == content
    assert configuration.sha256 == hashlib.sha256(content).hexdigest()
    assert configuration.collimators.count() == 24
    iv45 = configuration.collimators.get(bank="IV", beta_nominal_deg=45.0)
    assert (iv45.azimuth_deg, iv45.beta_deg) == (45.0, 45.028474)


def test_a_bad_calibrator_file_is_rejected_and_nothing_is_saved(configuration):
    before = counts()
    with pytest.raises(services.UploadRejected) as rejected:
        services.calibrator_configuration_create(
            calibrator=configuration.calibrator,
            file=services.UploadedFile("cal.csv", b"bank,azimuth_deg,beta_nominal_deg,beta_deg\nI,135,7.5,x\n"),
        )
    assert [str(e) for e in rejected.value.errors] == ["cal.csv:2: beta_deg 'x' is not a number"]
    assert counts() == before


def test_uploading_both_rtables_stores_them_and_reduces_the_plate(plate, seed_files, technician):
    reduction = services.rtables_upload(plate=plate, files=seed_files, user=technician)
    assert reduction.efl_mm == pytest.approx(153.3636, abs=1e-4)
    assert reduction.cfl_mm == pytest.approx(153.292, abs=5e-4)
    assert reduction.result["tipping"]["f_tan_epsilon_mm"] == pytest.approx(0.682, abs=5e-4)
    assert (reduction.fit_min_deg, reduction.cfl_criterion, reduction.created_by) == (20.0, "balanced", technician)
    stored = {r.diameter: r for r in RTable.objects.all()}
    assert sorted(stored) == ["I-II", "III-IV"]
    for file in seed_files:
        rtable = stored[file.name.removesuffix(".csv")]
        assert bytes(rtable.content) == file.content
        assert rtable.sha256 == hashlib.sha256(file.content).hexdigest()
        assert rtable.measurements.count() == 12
    assert set(reduction.rtables.all()) == set(stored.values())
    assert Measurement.objects.get(rtable__diameter="I-II", bank="II", beta_nominal_deg=45.0).line == 13


def test_one_rtable_waits_for_the_other_diameter(plate, seed_files):
    assert services.rtables_upload(plate=plate, files=seed_files[:1]) is None
    assert RTable.objects.count() == 1 and Reduction.objects.count() == 0
    reduction = services.rtables_upload(plate=plate, files=seed_files[1:])
    assert reduction.cfl_mm == pytest.approx(153.292, abs=5e-4)


def test_every_bad_file_of_an_upload_is_reported_and_nothing_is_saved(plate, seed_files):
    good = seed_files[0]
    before = counts()
    bad_a = services.UploadedFile("a.csv", good.content.replace(b"I,7.5,20.168", b"I,7.5,abc"))
    bad_b = services.UploadedFile("b.csv", b"")
    with pytest.raises(services.UploadRejected) as rejected:
        services.rtables_upload(plate=plate, files=[bad_a, seed_files[1], bad_b])
    assert [str(e) for e in rejected.value.errors] == [
        "a.csv:7: r_mm 'abc' is not a number",
        "b.csv:1: file is empty",
    ]
    assert counts() == before


def test_two_files_for_one_diameter_in_one_upload_are_refused(plate, seed_files):
    before = counts()
    again = services.UploadedFile("again.csv", seed_files[0].content)
    with pytest.raises(services.UploadRejected) as rejected:
        services.rtables_upload(plate=plate, files=[seed_files[0], again])
    assert str(rejected.value.errors[0]) == (
        "again.csv:1: a second r-table for diameter I-II in this upload (the first is I-II.csv)"
    )
    assert counts() == before


def test_a_reduction_the_core_refuses_rolls_back_the_upload(plate, seed_files):
    before = counts()
    with pytest.raises(services.UploadRejected) as rejected:
        services.rtables_upload(plate=plate, files=seed_files, fit_min_deg=40.0)
    assert "the tipping fit needs at least two" in str(rejected.value.errors[0])
    assert counts() == before


def test_a_new_upload_supersedes_the_old_rtable_and_both_stay(plate, seed_files):
    first = services.rtables_upload(plate=plate, files=seed_files)
    corrected = services.UploadedFile("I-II-remeasured.csv", seed_files[0].content.replace(b"152.368", b"152.369"))
    second = services.rtables_upload(plate=plate, files=[corrected])
    old = RTable.objects.get(file_name="I-II.csv")
    new = RTable.objects.get(file_name="I-II-remeasured.csv")
    assert old.superseded_at is not None and new.superseded_at is None
    assert new.supersedes == old
    assert bytes(old.content) == seed_files[0].content
    assert Reduction.objects.count() == 2
    assert set(second.rtables.values_list("file_name", flat=True)) == {"I-II-remeasured.csv", "III-IV.csv"}
    first.refresh_from_db()
    assert set(first.rtables.values_list("file_name", flat=True)) == {"I-II.csv", "III-IV.csv"}
    assert first.cfl_mm != second.cfl_mm


def test_re_reducing_adds_a_reduction_and_keeps_the_old(plate, seed_files):
    first = services.rtables_upload(plate=plate, files=seed_files)
    again = services.plate_reduce(plate=plate, cfl_criterion="least-squares", fit_min_deg=30.0)
    assert Reduction.objects.count() == 2
    assert again.cfl_criterion == "least-squares" and again.fit_min_deg == 30.0
    first.refresh_from_db()
    assert first.cfl_criterion == "balanced"
    assert first.cfl_mm == pytest.approx(153.292, abs=5e-4)


def test_the_database_allows_one_active_rtable_per_diameter(plate, seed_files):
    from django.db import IntegrityError, transaction

    services.rtables_upload(plate=plate, files=seed_files)
    with pytest.raises(IntegrityError), transaction.atomic():
        RTable.objects.create(plate=plate, diameter="I-II", file_name="x.csv", stored_as="rtables/x.csv",
                              sha256="0" * 64)


def test_a_file_name_too_long_to_store_is_refused(plate, seed_files):
    before = counts()
    long = services.UploadedFile("x" * 300 + ".csv", seed_files[0].content)
    with pytest.raises(services.UploadRejected) as rejected:
        services.rtables_upload(plate=plate, files=[long, seed_files[1]])
    assert rejected.value.errors[0].reason.startswith("the file name is longer than 255 characters")
    assert counts() == before


def test_a_fiducial_file_is_recognised_by_its_header_and_kept_as_received(plate, seed_files, technician):
    from calibration.models import FiducialFile
    from tests.factories import fiducial_file

    fiducials = fiducial_file("1A")
    reduction = services.rtables_upload(plate=plate, files=[*seed_files, fiducials], user=technician)
    assert reduction is not None and RTable.objects.count() == 2  # the fiducial file is not an r-table
    stored = FiducialFile.objects.get()
    assert (stored.plate, stored.file_name, bytes(stored.content)) == (plate, "1A-fiducials.csv", fiducials.content)
    # a corrected file supersedes it and reduces nothing (the Washer reduction does not use it)
    corrected = services.UploadedFile("1A-fiducials-v2.csv", fiducials.content.replace(b"A,238.0019", b"A,238.0021"))
    assert services.rtables_upload(plate=plate, files=[corrected], user=technician) is None
    assert Reduction.objects.count() == 1
    old, new = FiducialFile.objects.order_by("id")
    assert old.superseded_at is not None and new.supersedes == old and new.superseded_at is None
    assert bytes(old.content) == fiducials.content  # never changed


@pytest.mark.parametrize(("content", "expected"), [
    (b"point,x_mm,y_mm\nA,1,0\nB,-1,0\nC,0,1\n", "f.csv:1: missing the collimation mark D"),
    (b"point,x_mm,y_mm\nA,1,0\nQ,-1,0\n", "f.csv:3: unknown point 'Q'"),
])
def test_a_bad_fiducial_file_names_its_line_and_nothing_is_saved(plate, seed_files, content, expected):
    before = counts()
    with pytest.raises(services.UploadRejected) as rejected:
        services.rtables_upload(plate=plate, files=[*seed_files, services.UploadedFile("f.csv", content)])
    assert [str(e) for e in rejected.value.errors][0].startswith(expected)
    assert counts() == before


def test_two_fiducial_files_in_one_upload_are_refused(plate):
    from tests.factories import fiducial_file

    before = counts()
    with pytest.raises(services.UploadRejected) as rejected:
        services.rtables_upload(plate=plate, files=[fiducial_file("1A"), fiducial_file("2B")])
    assert "a second fiducial file in this upload (the first is 1A-fiducials.csv)" in str(rejected.value)
    assert counts() == before


def test_an_outermost_service_refuses_to_run_inside_a_callers_transaction(plate):
    """Its commit is its own (atomic(durable=True)): a caller cannot hold it open, or roll it back after."""
    from django.db import transaction

    with pytest.raises(RuntimeError, match="durable"), transaction.atomic():
        services.plate_create(calibration=plate.calibration, label="9Z")
    assert not plate.calibration.plates.filter(label="9Z").exists()
