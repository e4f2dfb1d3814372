"""Every staff page through the test client: it renders, its forms save through
the services, and every rejected upload shows its errors and saves nothing."""

import datetime
import re

import pytest
from django.contrib.auth.models import Group, User
from django.core.files.uploadedfile import SimpleUploadedFile
from django.core.management import call_command
from django.urls import reverse

from accounts.models import Authorisation
from accounts.roles import DEMO_USERS
from calibration import services
from calibration.models import Calibration, Camera, Customer, Plate, Reduction, RTable
from equipment.models import Calibrator
from reports import services as workflow_services
from tests.conftest import lab_row_counts as counts
from tests.factories import grant, once


@pytest.fixture
def staff_client(client, technician):
    client.force_login(technician)
    return client


@pytest.fixture
def reduced_plate(plate, seed_files, technician):
    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    return plate


def upload(name, content):
    return SimpleUploadedFile(name, content if isinstance(content, bytes) else content.encode(), "text/csv")


def test_every_page_renders_for_staff(staff_client, reduced_plate, technician):
    grant(technician, "Lab administrator")
    calibration = reduced_plate.calibration
    camera = calibration.camera
    calibrator = calibration.configuration.calibrator
    urls = [
        reverse("dashboard"),
        reverse("calibration:customers"), reverse("calibration:customer-new"),
        reverse("calibration:customer", args=[camera.customer.pk]),
        reverse("calibration:customer-edit", args=[camera.customer.pk]),
        reverse("calibration:cameras"), reverse("calibration:camera-new"),
        reverse("calibration:camera", args=[camera.pk]), reverse("calibration:camera-edit", args=[camera.pk]),
        reverse("calibration:calibrators"), reverse("calibration:calibrator-new"),
        reverse("calibration:calibrator", args=[calibrator.pk]),
        reverse("calibration:calibrator-edit", args=[calibrator.pk]),
        reverse("calibration:calibrations"), reverse("calibration:calibration-new"),
        reverse("calibration:calibration", args=[calibration.pk]),
        reverse("calibration:calibration-edit", args=[calibration.pk]),
        reverse("calibration:plate", args=[reduced_plate.pk]),
        reverse("api-docs"),
    ]
    for url in urls:
        response = staff_client.get(url)
        assert response.status_code == 200, url


def test_pages_are_for_staff_only(client, reduced_plate, db):
    customer_user = User.objects.create_user("someone", password="x")
    customer_user.groups.add(Group.objects.get_or_create(name="Customer")[0])
    url = reverse("calibration:plate", args=[reduced_plate.pk])
    for page in (url, reverse("dashboard")):  # anonymous: to the login page
        response = client.get(page)
        assert response.status_code == 302 and response["Location"].startswith(reverse("login"))
    client.force_login(customer_user)
    assert client.get(url).status_code == 403
    assert client.get(reverse("calibration:customers")).status_code == 403


def test_unknown_objects_are_404(staff_client):
    for name in ("customer", "camera", "calibrator", "calibration", "plate"):
        assert staff_client.get(reverse(f"calibration:{name}", args=[4242])).status_code == 404, name


def test_create_customer_camera_calibrator_calibration_and_plate(staff_client, seed_dir, technician):
    grant(technician, "Lab administrator")
    response = staff_client.post(reverse("calibration:customer-new"),
                                 {"name": "Aero Survey", "address": "Field 1", "contact": "ops@example.org"})
    customer = Customer.objects.get(name="Aero Survey")
    assert response.status_code == 302 and response["Location"] == customer.get_absolute_url()

    staff_client.post(reverse("calibration:camera-new"), {
        "customer": customer.pk, "make": "Wild", "model": "RC8", "serial": "4711",
        "nominal_focal_length_mm": "152.4", "format": "230 x 230 mm",
    })
    camera = Camera.objects.get(serial="4711")

    staff_client.post(reverse("calibration:calibrator-new"), {"name": "Multicollimator", "serial": "MC-9"})
    calibrator = Calibrator.objects.get(serial="MC-9")
    response = staff_client.post(reverse("calibration:configuration-new", args=[calibrator.pk]), {
        "file": upload("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()),
        "traceability": "Report 123", "calibrated_on": "2026-01-15",
    })
    assert response.status_code == 302
    configuration = calibrator.configurations.get()
    assert configuration.collimators.count() == 24
    assert configuration.calibrated_on == datetime.date(2026, 1, 15)

    staff_client.post(reverse("calibration:calibration-new"), {
        "camera": camera.pk, "configuration": configuration.pk, "received_on": "2026-12-01",
        "calibrated_on": "2026-12-02", "temperature_c": "20.5",
    })
    calibration = Calibration.objects.get(camera=camera)
    assert calibration.technician == technician

    response = staff_client.post(reverse("calibration:plate-new", args=[calibration.pk]),
                                 {"label": "1A", "orientation_deg": "0"})
    plate = Plate.objects.get(calibration=calibration, label="1A")
    assert response["Location"] == plate.get_absolute_url()


def test_form_errors_are_shown_and_nothing_is_saved(staff_client, plate):
    before = counts()
    response = staff_client.post(reverse("calibration:camera-new"), {
        "customer": plate.calibration.camera.customer.pk, "make": "X", "model": "Y", "serial": "Z",
        "nominal_focal_length_mm": "-5",
    })
    assert response.status_code == 400
    assert response.context["form"].errors["nominal_focal_length_mm"] == ["A focal length is positive."]
    response = staff_client.post(reverse("calibration:calibration-new"), {
        "camera": plate.calibration.camera.pk, "configuration": plate.calibration.configuration.pk,
        "received_on": "2026-12-05", "calibrated_on": "2026-12-01",
    })
    assert "before the date the camera was received" in response.content.decode()
    response = staff_client.post(reverse("calibration:plate-new", args=[plate.calibration.pk]),
                                 {"label": "1A", "orientation_deg": "0"})
    assert response.status_code == 400
    assert "already has a plate 1A" in response.content.decode()
    response = staff_client.post(reverse("calibration:plate-new", args=[plate.calibration.pk]),
                                 {"label": "2B", "orientation_deg": "400"})
    assert "from 0 to less than 360" in response.content.decode()
    assert counts() == before


def test_a_bad_calibrator_file_is_shown_with_its_line(staff_client, configuration, technician):
    grant(technician, "Lab administrator")
    before = counts()
    bad = b"bank,azimuth_deg,beta_nominal_deg,beta_deg\nI,135,7.5,7.49\nI,135,15,abc\n"
    response = staff_client.post(reverse("calibration:configuration-new", args=[configuration.calibrator.pk]),
                                 {"file": upload("cal.csv", bad)})
    assert response.status_code == 400
    html = response.content.decode()
    assert "Nothing was saved" in html
    assert "cal.csv" in html and ">3<" in html and "beta_deg &#x27;abc&#x27; is not a number" in html
    assert counts() == before


def test_a_calibrator_due_before_its_calibration_is_refused_at_its_field(staff_client, configuration, technician,
                                                                         seed_dir):
    grant(technician, "Lab administrator")
    before = counts()
    url = reverse("calibration:configuration-new", args=[configuration.calibrator.pk])
    response = staff_client.post(url, {"file": upload("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()),
                                       "calibrated_on": "2026-06-01", "calibration_due": "2026-05-31"})
    assert response.status_code == 400
    assert "The due date is before the calibrator&#x27;s calibration date." in response.content.decode()
    assert counts() == before
    response = staff_client.post(url, {"file": upload("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()),
                                       "calibrated_on": "2026-06-01", "calibration_due": "2027-06-01"})
    assert response.status_code == 302
    assert configuration.calibrator.configurations.order_by("-id").first().calibration_due.isoformat() == "2027-06-01"


def test_uploading_both_rtables_shows_the_reduction_and_figures(staff_client, plate, seed_dir):
    response = staff_client.post(reverse("calibration:plate-upload", args=[plate.pk]), {
        "files": [upload("I-II.csv", (seed_dir / "I-II.csv").read_bytes()),
                  upload("III-IV.csv", (seed_dir / "III-IV.csv").read_bytes())],
        "fit_min_deg": "20", "cfl_criterion": "balanced", **once(),
    }, follow=True)
    assert response.status_code == 200
    html = response.content.decode()
    assert "Stored 2 r-tables and reduced the plate." in html
    assert "153.368" in html and "153.359" in html and "153.292" in html
    assert html.count('<svg') == 3 and html.count('class="plot"') == 3  # Figure 3 and two Figure 5
    assert "Figure 5. Diameter I-II" in html and "Figure 3." in html
    assert "0.528 toward A" in html and "0.433 toward D" in html
    assert Reduction.objects.filter(plate=plate).count() == 1


BAD_UPLOADS = [
    ("I-II.csv", lambda seed: seed.replace("I,7.5,20.168", "I,7.5,abc"), 7, "r_mm &#x27;abc&#x27; is not a number"),
    ("I-II.csv", lambda seed: "", 1, "file is empty"),
    ("I-II.csv", lambda seed: seed.replace("II,", "III,"), 8, "are not one diameter of the calibrator"),
    ("I-II.xlsx", lambda seed: "PK\x03\x04garbage", 1, "not a readable .xlsx workbook"),
]


@pytest.mark.parametrize("name,make,line,reason", BAD_UPLOADS)
def test_every_upload_error_is_shown_and_nothing_is_saved(staff_client, plate, seed_dir, name, make, line, reason):
    before = counts()
    seed = (seed_dir / "I-II.csv").read_text()
    response = staff_client.post(reverse("calibration:plate-upload", args=[plate.pk]), {
        "files": [upload(name, make(seed)), upload("III-IV.csv", (seed_dir / "III-IV.csv").read_bytes())],
        "fit_min_deg": "20", "cfl_criterion": "balanced", **once(),
    })
    assert response.status_code == 400
    html = response.content.decode()
    assert "Nothing was saved" in html
    assert f"<td>{name}</td><td class=\"num\">{line}</td><td>" in html
    assert reason in html
    assert counts() == before


def test_all_errors_of_an_upload_are_listed(staff_client, plate, seed_dir):
    seed = (seed_dir / "I-II.csv").read_text()
    response = staff_client.post(reverse("calibration:plate-upload", args=[plate.pk]), {
        "files": [upload("a.csv", seed.replace("I,45,152.368", "I,45,-1")), upload("b.csv", "junk")],
        "fit_min_deg": "20", "cfl_criterion": "balanced", **once(),
    })
    errors = response.context["upload_errors"]
    assert [(e.source, e.line) for e in errors] == [("a.csv", 2), ("b.csv", 1)]


def test_an_upload_without_files_or_with_bad_parameters_is_a_form_error(staff_client, plate, seed_dir):
    before = counts()
    response = staff_client.post(reverse("calibration:plate-upload", args=[plate.pk]),
                                 {"fit_min_deg": "20", "cfl_criterion": "balanced", **once()})
    assert response.status_code == 400 and "Choose one or more r-table files." in response.content.decode()
    response = staff_client.post(reverse("calibration:plate-upload", args=[plate.pk]), {
        "files": [upload("I-II.csv", (seed_dir / "I-II.csv").read_bytes())],
        "fit_min_deg": "nan", "cfl_criterion": "median", **once(),
    })
    assert response.status_code == 400
    assert set(response.context["upload_form"].errors) == {"fit_min_deg", "cfl_criterion"}
    assert counts() == before


def test_too_many_files_are_refused(staff_client, plate, seed_dir):
    files = [upload(f"{i}.csv", (seed_dir / "I-II.csv").read_bytes()) for i in range(21)]
    response = staff_client.post(reverse("calibration:plate-upload", args=[plate.pk]),
                                 {"files": files, "fit_min_deg": "20", "cfl_criterion": "balanced", **once()})
    assert response.status_code == 400
    assert "At most 20 files at once; 21 were sent." in response.content.decode()
    # the API, by the same one declaration (#32: it read the limit from the page's form)
    from rest_framework.test import APIClient

    from calibration.reduction import MAX_FILES_PER_UPLOAD

    api = APIClient()
    api.force_authenticate(response.wsgi_request.user)
    files = [upload(f"{i}.csv", (seed_dir / "I-II.csv").read_bytes()) for i in range(MAX_FILES_PER_UPLOAD + 1)]
    refused = api.post(reverse("api-plate-rtables", args=[plate.pk]), {"files": files}, format="multipart")
    assert refused.status_code == 400
    message = f"Ensure this field has no more than {MAX_FILES_PER_UPLOAD} elements."
    assert refused.json()["errors"] == [{"file": "files", "line": None, "message": message}]
    assert not plate.rtables.exists()


def test_reduce_again_adds_a_reduction_and_keeps_the_old_one(staff_client, reduced_plate):
    url = reverse("calibration:plate-reduce", args=[reduced_plate.pk])
    response = staff_client.post(url, {"fit_min_deg": "30", "cfl_criterion": "least-squares"}, follow=True)
    assert "the earlier reductions are kept" in response.content.decode()
    reductions = list(Reduction.objects.filter(plate=reduced_plate).order_by("id"))
    assert [(r.fit_min_deg, r.cfl_criterion) for r in reductions] == [(20.0, "balanced"), (30.0, "least-squares")]
    # the earlier one can still be opened, and says it is not the latest
    response = staff_client.get(reductions[0].get_absolute_url())
    assert "an earlier reduction" in response.content.decode()
    assert response.context["reduction"] == reductions[0]
    assert staff_client.get(reduced_plate.get_absolute_url() + "?reduction=99999").status_code == 404


def test_reduce_again_with_too_few_fit_angles_shows_why(staff_client, reduced_plate):
    before = counts()
    response = staff_client.post(reverse("calibration:plate-reduce", args=[reduced_plate.pk]),
                                 {"fit_min_deg": "40", "cfl_criterion": "balanced"})
    assert response.status_code == 400
    assert "the tipping fit needs at least two" in response.content.decode()
    assert counts() == before


def test_calibration_page_shows_each_plate_and_their_mean(staff_client, reduced_plate, seed_files):
    check = Plate.objects.create(calibration=reduced_plate.calibration, label="2B", orientation_deg=180.0)
    services.rtables_upload(plate=check, files=seed_files)
    response = staff_client.get(reduced_plate.calibration.get_absolute_url())
    html = response.content.decode()
    # Part 1's mean, demoted under the certified CFL (#31, 4): not bold, not the certificate's
    assert '<tr class="part1-mean"><td>Part 1 mean of 2 plates <span class="small">(not certified)</span>' in html
    mean = response.context["summary"].mean
    # the same r-tables turned 180 degrees: the points of symmetry cancel, the CFL is the same
    assert mean["cfl_mm"] == pytest.approx(153.292, abs=5e-4)
    assert mean["point_of_symmetry_x_mm"] == pytest.approx(0.0, abs=1e-9)


def test_camera_history_lists_calibrations_with_a_cfl_trend(staff_client, reduced_plate, seed_files, technician):
    first = reduced_plate.calibration
    second = Calibration.objects.create(camera=first.camera, configuration=first.configuration,
                                        calibrated_on=datetime.date(2027, 6, 1))
    later = Plate.objects.create(calibration=second, label="1A")
    services.rtables_upload(plate=later, files=seed_files)
    undated = Calibration.objects.create(camera=first.camera, configuration=first.configuration)
    services.rtables_upload(plate=Plate.objects.create(calibration=undated, label="1A"), files=seed_files)
    response = staff_client.get(first.camera.get_absolute_url())
    assert response.context["trend_svg"] is None  # no certified figures yet: no trend to draw
    for calibration in (first, second, undated):
        workflow_services.certified_evaluation(calibration=calibration)
    response = staff_client.get(first.camera.get_absolute_url())
    html = response.content.decode()
    # the table states each calibration's certified CFL with U, as its certificate would (issue #22, 2)
    assert html.count("<td class=\"num\" data-label=\"CFL (mm)\">153.288 ± ") == 3 and "CFL, Part 1" not in html
    assert {entry.calibration for entry in response.context["history"]} == {undated, first, second}
    svg = response.context["trend_svg"]
    # the certified CFL (153.288, U 0.01 or so) of the two dated calibrations, drafts drawn open, dates only
    assert svg and "<svg" in svg and "not issued yet" in svg and "153.288" in svg
    assert re.search(r">20\d\d-\d\d-\d\d<", svg) and "00:00" not in svg  # a date axis, no time of day
    assert svg.count(">153.288<") == 2  # the undated calibration is left out
    ticks = [float(v) for v in re.findall(r">(1\d\d\.\d{3})<", svg)]
    assert ticks and max(ticks) - min(ticks) < 0.2  # a sensible axis: a few U about the values, not 145-160


def test_list_search_sort_and_pagination(staff_client, technician, db):
    Customer.objects.bulk_create(Customer(name=f"Customer {i:03d}", contact=f"c{i}@x") for i in range(60))
    response = staff_client.get(reverse("calibration:customers"))
    assert response.context["page"].paginator.count == 60
    assert len(response.context["page"].object_list) == 25
    response = staff_client.get(reverse("calibration:customers"), {"sort": "-name", "page": "1"})
    assert response.context["page"].object_list[0].name == "Customer 059"
    response = staff_client.get(reverse("calibration:customers"), {"q": "Customer 04"})
    assert [c.name for c in response.context["page"].object_list] == [f"Customer 04{i}" for i in range(10)]
    response = staff_client.get(reverse("calibration:customers"), {"sort": "nonsense", "page": "999"})
    assert response.status_code == 200 and response.context["page"].number == 3


def test_plate_page_shows_tables_5_and_8_and_the_summary(staff_client, reduced_plate):
    response = staff_client.get(reverse("calibration:plate", args=[reduced_plate.pk]))
    assert response.status_code == 200
    result = response.context["result"]  # the worked example of METHOD.md part 1 (Washer's plate 1A)
    assert [d["efl_mm"] for d in result["diameters"]] == pytest.approx([153.368, 153.359], abs=5e-4)
    assert result["cfl_mm"] == pytest.approx(153.292, abs=5e-4)
    assert result["tipping"]["epsilon_deg"] == pytest.approx(0.2549, abs=5e-5)
    assert result["point_of_symmetry_mm"] == pytest.approx({"x": -0.528, "y": 0.433}, abs=5e-4)
    html = response.content.decode()  # and the page prints them, minus signs true minus signs
    for printed in (">153.368<", ">153.359<", "153.292 mm", "0.2549", "\u22120.528", "0.433", "Table 5", "Table 8"):
        assert printed in html, printed


def test_plate_page_without_reduction_says_so(staff_client, plate):
    response = staff_client.get(reverse("calibration:plate", args=[plate.pk]))
    assert response.status_code == 200 and response.context["reduction"] is None
    assert "no reduction yet" in response.content.decode()


def test_dashboard_lists_calibrations_with_a_constant_number_of_queries(
    staff_client, reduced_plate, django_assert_max_num_queries
):
    # one of them the certificates of the rows shown; three the user's authorisations (do their roles hold?),
    # their grants awaiting confirmation and the work nobody holds; one the calibrations waiting for a decision
    with django_assert_max_num_queries(15):
        response = staff_client.get(reverse("dashboard"))
    assert response.status_code == 200
    assert [c.pk for c in response.context["queues"]["in_progress"]] == [reduced_plate.calibration_id]
    assert "Wild RC8 s/n 4711" in response.content.decode()


# --- the demo lab (make run) -------------------------------------------------


def test_a_demo_load_that_stopped_is_said_not_taken_for_a_demo(db):
    """Each service of the demo commits on its own (its transaction is the outermost): a load that stopped
    half-way leaves its calibrator, and loading again says so rather than calling it the demo lab."""
    from django.core.management.base import CommandError

    from tests.factories import a_calibrator

    a_calibrator("DEMO-MC-01")
    with pytest.raises(CommandError, match="loaded in part"):
        call_command("load_demo")
    assert not Calibration.objects.exists()


def test_load_demo_creates_the_lab_once(db):
    call_command("load_demo")
    call_command("load_demo")
    issued, draft = Calibration.objects.order_by("calibrated_on")
    assert (issued.status, draft.status) == ("issued", "in_progress")
    certificate = issued.certificates.get()
    assert certificate.signatory.get_full_name() == "Sam Signer"
    assert certificate.signatory_role == "Head of the calibration laboratory"
    for calibration in (issued, draft):
        plate = calibration.plates.get(label="1A")
        assert RTable.objects.filter(plate=plate).count() == 2
        assert Reduction.objects.get(plate=plate).cfl_mm == pytest.approx(153.292, abs=5e-4)
    for name, role in DEMO_USERS.items():
        user = User.objects.get(username=name)
        assert user.check_password("calibrate") and list(user.groups.values_list("name", flat=True)) == [role]
    # four eyes in a laboratory with one administrator: the site's superuser appointed it and confirmed the
    # grants it made (issue #29, 5)
    site = User.objects.get(username="site", is_superuser=True)
    assert not site.groups.exists()
    grants = Authorisation.objects.exclude(user__username="labadmin")
    assert grants.count() == 4 and {(g.granted_by.username, g.confirmed_by) for g in grants} == {("labadmin", site)}
    first = Authorisation.objects.get(user__username="labadmin")
    assert (first.work, first.granted_by, first.awaiting_confirmation) == ("administer", site, False)


def test_the_demo_is_the_papers_two_plates_at_the_labs_u(db):
    """The demo's two-plate calibration is plates 1A and 2B of the paper, no plate repeating another's
    r-tables; u(r) is at most 3 um (never a value chosen to pass the check) and sigma0 at most 2.5."""
    from reports.certification import certified_figures

    call_command("load_demo")
    for calibration in Calibration.objects.all():
        digests = [sorted(RTable.objects.filter(plate=plate).values_list("sha256", flat=True))
                   for plate in calibration.plates.order_by("label")]
        assert [p.label for p in calibration.plates.order_by("label")] == ["1A", "2B"]
        assert len({tuple(d) for d in digests}) == len(digests) and len({h for d in digests for h in d}) == 4
        document = certified_figures(calibration)
        assert document["inputs"]["u_r_mm"] <= 0.003
        assert document["model_check"]["sigma0"] <= 2.5 and document["distortion_model"]["asymmetry_used"]
        assert document["model_check"]["failed"]  # the seed's check fails at the lab's u(r); it stays failed


def test_demo_plate_page_renders_for_the_demo_technician(client, db):
    call_command("load_demo")
    response = client.post(reverse("login"), {"username": "tech", "password": "calibrate"})
    assert response.status_code == 302
    plate = Plate.objects.filter(label="1A").first()
    response = client.get(reverse("calibration:plate", args=[plate.pk]))
    assert response.status_code == 200
    assert response.context["result"]["diameters"][0]["efl_mm"] == pytest.approx(153.368, abs=5e-4)
    assert ">153.368<" in response.content.decode()


def test_resolving_power_is_typed_one_line_per_angle(staff_client, plate):
    calibration = plate.calibration
    url = reverse("calibration:calibration-edit", args=[calibration.pk])
    fields = {"camera": calibration.camera_id, "configuration": calibration.configuration_id}
    before = counts()
    response = staff_client.post(url, {**fields, "resolving_power": "0, 56, 56\n7.5, 53, x"})
    assert response.status_code == 400 and counts() == before
    assert "Line 2: give the field angle, the radial and the tangential resolving power" in response.content.decode()
    response = staff_client.post(url, {**fields, "resolving_power": "15, 50, 45\n7.5, 53, 50"})
    assert response.status_code == 400 and "the field angles must ascend: 7.5 after 15" in response.content.decode()
    response = staff_client.post(url, {**fields, "resolving_power": "0, 56, 56\n\n7.5; 53; 50", "shutter": "Lens"})
    assert response.status_code == 302
    calibration.refresh_from_db()
    assert calibration.resolving_power == [{"beta_deg": 0.0, "radial_lpmm": 56.0, "tangential_lpmm": 56.0},
                                           {"beta_deg": 7.5, "radial_lpmm": 53.0, "tangential_lpmm": 50.0}]
    page = staff_client.get(reverse("calibration:calibration", args=[calibration.pk])).content.decode()
    assert "0°: 56 / 56 · 7.5°: 53 / 50 lines/mm" in page and "no AWAR" in page  # the camera's format is not given
    assert "<dt>Shutter</dt><dd>Lens</dd>" in page and "<dt>Magazine</dt>" not in page


def test_a_received_file_downloads_as_received(staff_client, reduced_plate, seed_files):
    rtable = reduced_plate.rtables.get(diameter="I-II")
    page = staff_client.get(reduced_plate.get_absolute_url()).content.decode()
    url = reverse("calibration:received-file", args=[reduced_plate.pk, "rtable", rtable.pk])
    assert f'href="{url}"' in page and 'href="#diameter-I-II"' in page  # and the page's own navigation
    response = staff_client.get(url)
    assert response.status_code == 200 and response.content == seed_files[0].content
    assert response["Content-Disposition"] == 'attachment; filename="I-II.csv"'
    assert response["X-Content-SHA256"] == rtable.sha256
    assert staff_client.get(reverse("calibration:received-file", args=[reduced_plate.pk + 99, "rtable",
                                                                        rtable.pk])).status_code == 404
    assert staff_client.get(reverse("calibration:received-file", args=[reduced_plate.pk, "pdf", 1])).status_code == 404


@pytest.mark.parametrize(("received", "downloads_as"), [
    ('I-II.csv"; filename*=UTF-8\'\'evil.hta', 'attachment; filename="I-II.csv__ filename__UTF-8__evil.csv"'),
    ("I-II.hta", 'attachment; filename="I-II.csv"'),  # read as CSV, downloaded as CSV (issue #29, 7)
    ("I-II", 'attachment; filename="I-II.csv"'),
    ("..\\..\\plates/I-II.csv", 'attachment; filename="I-II.csv"'),
    ("Tafel α.csv", "attachment; filename*=utf-8''Tafel%20%CE%B1.csv"),
])
def test_a_received_files_name_cannot_change_the_download_header(staff_client, reduced_plate, received, downloads_as):
    """The name a file arrived under is kept as received, but the download header is built by Django from a
    cleaned name: a quote cannot close the filename and add a filename* (it downloaded as evil.hta)."""
    rtable = reduced_plate.rtables.get(diameter="I-II")
    type(rtable).objects.filter(pk=rtable.pk).update(file_name=received)
    response = staff_client.get(reverse("calibration:received-file", args=[reduced_plate.pk, "rtable", rtable.pk]))
    assert response.status_code == 200 and response["Content-Disposition"] == downloads_as
    assert type(rtable).objects.get(pk=rtable.pk).file_name == received


def test_every_form_page_has_a_way_back(staff_client, reduced_plate):
    calibration = reduced_plate.calibration
    for url, back in ((reverse("calibration:customer-new"), reverse("calibration:customers")),
                      (reverse("calibration:camera-new"), reverse("calibration:cameras")),
                      (reverse("calibration:calibration-new"), reverse("calibration:calibrations")),
                      (reverse("calibration:calibration-edit", args=[calibration.pk]), calibration.get_absolute_url())):
        assert f'<a href="{back}">Cancel</a>' in staff_client.get(url).content.decode(), url


def test_the_lab_administrator_manages_staff_accounts_without_the_admin(client, people):
    from accounts.models import ApiToken
    from accounts.roles import LAB_ADMIN, REVIEWER
    from accounts.tokens import new_token
    from tests.factories import grant, invitation_link

    admin = grant(people["signatory"], LAB_ADMIN)
    client.force_login(people["tech"])
    assert client.get(reverse("calibration:staff")).status_code == 403  # not the technician's
    client.force_login(admin)
    page = client.get(reverse("calibration:staff")).content.decode()
    assert 'href="/staff/"' in page and "tech" in page
    # invite a colleague: an account without a password, and the link to choose one mailed to them alone
    response = client.post(reverse("calibration:staff"), {"username": "newrev", "roles": [REVIEWER],
                                                          "first_name": "New", "last_name": "Reviewer",
                                                          "email": "newrev@example.org"}, follow=True)
    link = invitation_link("newrev@example.org")
    assert response.status_code == 200 and "/accounts/invitation/" in link
    assert link not in response.content.decode() and "mailed to newrev@example.org" in response.content.decode()
    invited = User.objects.get(username="newrev")
    assert not invited.has_usable_password() and list(invited.groups.values_list("name", flat=True)) == [REVIEWER]
    assert client.post(reverse("calibration:staff"), {"username": "NEWREV", "roles": [REVIEWER],
                                                      "email": "x@example.org"}).status_code == 400
    # give a role, take one, deactivate: the account keeps its work, loses its tokens
    tech = people["tech"]
    new_token(tech)
    client.post(reverse("calibration:staff-edit", args=[tech.pk]), {"roles": ["Technician", REVIEWER], "active": "on"})
    assert set(tech.groups.values_list("name", flat=True)) == {"Technician", REVIEWER}
    client.post(reverse("calibration:staff-edit", args=[tech.pk]), {"roles": ["Technician"]})
    tech.refresh_from_db()
    assert not tech.is_active and not ApiToken.objects.filter(user=tech).exists()
    assert set(tech.groups.values_list("name", flat=True)) == {"Technician"}
    # nobody locks themselves out
    response = client.post(reverse("calibration:staff-edit", args=[admin.pk]), {"roles": ["Signatory"],
                                                                              "active": "on"}, follow=True)
    assert "You cannot take the lab administrator role from yourself" in response.content.decode()
    assert admin.groups.filter(name=LAB_ADMIN).exists()
    # nobody authorises themselves: the administrator (a signatory too) gives himself no Technician role
    from audit.models import AuditEvent

    events = AuditEvent.objects.count()
    response = client.post(reverse("calibration:staff-edit", args=[admin.pk]),
                           {"roles": [LAB_ADMIN, "Technician", "Signatory"], "active": "on"}, follow=True)
    assert "You cannot give yourself the role Technician" in response.content.decode()
    assert set(admin.groups.values_list("name", flat=True)) == {LAB_ADMIN, "Signatory"}
    assert AuditEvent.objects.count() == events
    # nor changes a superuser's account
    root = User.objects.create_superuser("root", password="x")
    response = client.post(reverse("calibration:staff-edit", args=[root.pk]), {"roles": [], "active": ""},
                           follow=True)
    root.refresh_from_db()
    assert root.is_active and "superuser" in response.content.decode()
    # the title a signatory's certificates print: given at the invitation, changed on the page, audited
    client.post(reverse("calibration:staff"), {"username": "newsig", "roles": ["Signatory"],
                                               "email": "newsig@example.org",
                                               "title": "Deputy head of the laboratory"})
    signer = User.objects.get(username="newsig")
    assert signer.staff_profile.title == "Deputy head of the laboratory"
    assert 'value="Deputy head of the laboratory"' in client.get(reverse("calibration:staff")).content.decode()
    client.post(reverse("calibration:staff-edit", args=[signer.pk]), {"roles": ["Signatory"], "active": "on",
                                                                      "title": "  Head of   the laboratory "})
    signer.staff_profile.refresh_from_db()
    assert signer.staff_profile.title == "Head of the laboratory"
    from audit.models import AuditEvent
    assert AuditEvent.objects.order_by("-id").first().data["title"] == ["Deputy head of the laboratory",
                                                                        "Head of the laboratory"]
    response = client.post(reverse("calibration:staff-edit", args=[signer.pk]), {
        "roles": ["Technician"], "active": "on", "title": "x" * 101}, follow=True)
    assert "A title has at most 100 characters." in response.content.decode()
    assert list(signer.groups.values_list("name", flat=True)) == ["Signatory"]  # nothing saved halfway


def test_breadcrumbs_place_the_record_and_start_from_the_list_the_user_came_from(staff_client, reduced_plate):
    plate = reduced_plate
    calibration, camera = plate.calibration, plate.calibration.camera

    def crumbs(url):
        html = staff_client.get(url).content.decode()
        nav = re.search(r'<nav class="breadcrumbs"[^>]*>(.*?)</nav>', html, re.S).group(1)
        return re.findall(r'<a href="([^"]*)">([^<]*)</a>', nav), re.search(r'aria-current="page">([^<]*)<', nav)[1]

    links, here = crumbs(plate.get_absolute_url())  # straight to the page: its usual list
    assert links == [("/calibrations/", "Calibrations"), (camera.customer.get_absolute_url(), str(camera.customer)),
                     (camera.get_absolute_url(), str(camera)),
                     (calibration.get_absolute_url(), f"Calibration #{calibration.pk}")]
    assert here == f"Plate {plate.label}"
    # an unknown column sorts by the default, newest first (it was a 500)
    assert staff_client.get("/calibrations/?sort=-calibrated_on").status_code == 200
    staff_client.get("/calibrations/?q=4711&sort=-calibrated")  # a search: the way back keeps it
    links, _ = crumbs(plate.get_absolute_url())
    assert links[0] == ("/calibrations/?q=4711&amp;sort=-calibrated", "Calibrations")
    assert crumbs(calibration.get_absolute_url())[0][0] == links[0]  # and on the way down, page after page
    staff_client.get("/dashboard/")
    assert crumbs(camera.get_absolute_url())[0][0] == ("/dashboard/", "Dashboard")
    staff_client.get("/calibrators/")  # a list that does not lead to cameras leaves their usual one
    assert crumbs(camera.get_absolute_url())[0][0] == ("/cameras/", "Cameras")
    calibrator = calibration.configuration.calibrator
    assert crumbs(calibrator.get_absolute_url()) == ([("/calibrators/", "Calibrators")], str(calibrator))
    form = staff_client.get(reverse("calibration:camera-edit", args=[camera.pk])).content.decode()
    assert f'<a href="{camera.get_absolute_url()}">{camera}</a>' in form and "Edit" in form


def test_a_column_of_nominal_field_angles_has_one_format(staff_client, reduced_plate):
    calibrator = reduced_plate.calibration.configuration.calibrator
    html = staff_client.get(calibrator.get_absolute_url()).content.decode()
    nominal = re.findall(r'<tr><td>[IV]+</td><td class="num">[^<]*</td><td class="num">([^<]*)</td>', html)
    assert len(nominal) == 24 and all(re.fullmatch(r"\d+\.\d", v) for v in nominal), nominal  # 15.0, not 15
    assert {"7.5", "15.0", "45.0"} <= set(nominal)
    plate = staff_client.get(reduced_plate.get_absolute_url()).content.decode()
    table5 = re.findall(r'<tr(?: class="used")?><td class="num">([^<]*)</td><td class="num">', plate)
    assert table5 and all(re.fullmatch(r"\d+\.\d", v) for v in table5), table5


def test_an_uploaded_workbook_is_read_in_a_confined_child_and_its_limits_answer_on_the_page(
        staff_client, plate, seed_dir, monkeypatch):
    """Issue #29, 7: the workbook's parse runs in the child of the verify pages' checks, not in the server's
    worker. With the same seed as a workbook, the child's answer reduces the plate; with a child given too
    little memory to load openpyxl, the page says the workbook could not be read, naming it, and saves
    nothing."""
    import csv
    import io

    import openpyxl

    from calibration.reduction import readers
    from common import confined

    def workbook(name):
        book = openpyxl.Workbook()
        for row in csv.reader(io.StringIO((seed_dir / name).read_text())):
            book.active.append([row[0], *map(float, row[1:])] if row[0] in ("I", "II", "III", "IV") else row)
        buffer = io.BytesIO()
        book.save(buffer)
        return buffer.getvalue()

    assert readers.workbook_reader is confined.workbook_rows
    form = {"fit_min_deg": "20", "cfl_criterion": "balanced"}
    url = reverse("calibration:plate-upload", args=[plate.pk])
    monkeypatch.setitem(confined.WORKBOOK_LIMITS, "memory_bytes", 16 * 2**20)
    before = counts()
    response = staff_client.post(url, {"files": [upload("I-II.xlsx", workbook("I-II.csv")),
                                                 upload("III-IV.csv", (seed_dir / "III-IV.csv").read_bytes())],
                                       **form, **once()})
    html = response.content.decode()
    assert response.status_code == 400 and '<td>I-II.xlsx</td><td class="num">1</td>' in html
    assert "could not be read within the server&#x27;s limits (its check needed more than 16 MB" in html
    assert counts() == before
    monkeypatch.setitem(confined.WORKBOOK_LIMITS, "memory_bytes", confined.MEMORY_BYTES)
    response = staff_client.post(url, {"files": [upload("I-II.xlsx", workbook("I-II.csv")),
                                                 upload("III-IV.xlsx", workbook("III-IV.csv"))],
                                       **form, **once()}, follow=True)
    assert "Stored 2 r-tables and reduced the plate." in response.content.decode()
    assert Reduction.objects.get(plate=plate).cfl_mm == pytest.approx(153.292, abs=5e-4)
