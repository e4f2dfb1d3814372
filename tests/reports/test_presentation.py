"""One presentation of the certified figures (issue #22, 2): the calibration page, the camera's history, the
customers' portal and the certificate's first page state the CFL, the PPA and the PoS with the same names,
frames, units and digits."""

import subprocess

from django.urls import reverse

from reports import presentation, services
from tests.factories import PASSWORD, accepted, new_calibration


def test_every_page_states_the_certified_figures_alike(client, lab_setup, seed_dir, people, tmp_path):
    from reports.models import CustomerMembership
    from tests.factories import CUSTOMER, make_user

    calibration = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A", "2B"), fiducials=True)
    certificate = services.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                             password=PASSWORD)
    result = certificate.certified.result
    cfl, fiducials = result["cfl_mm"], result["fiducials"]
    # the figures from their numbers: mm to 0.001 with a true minus sign, U = k u
    value = f"{cfl['value']:.3f}"
    expanded = f"{cfl['expanded_uncertainty']:.3f}"
    ppa_x = f"{fiducials['ppa_mm']['x']['value']:.3f}".replace("-", "−")
    figures = {f.key: f for f in presentation.headline(result)}
    assert (figures["cfl"].value, figures["cfl"].expanded) == (value, expanded)
    assert figures["ppa_mm_fc_x"].name == "PPA x, from FC" and figures["ppa_mm_fc_x"].value == ppa_x
    assert figures["pos_ppa_x"].name == "PoS x, from the PPA" and figures["tip"].unit == "′"

    client.force_login(people["reviewer"])
    page = client.get(calibration.get_absolute_url()).content.decode()
    assert "<strong>Calibrated focal length (CFL)" in page and f'<strong class="cfl">{value}</strong>' in page
    assert f"± {expanded}" in page and "PPA x, from FC</td>" in page and "PoS x, from FC</td>" in page
    camera = client.get(calibration.camera.get_absolute_url()).content.decode()
    assert f"{value} ± {expanded}" in camera and "CFL, Part 1" not in camera
    customer = make_user("client", CUSTOMER)
    CustomerMembership.objects.create(user=customer, customer=calibration.camera.customer)
    client.force_login(customer)
    assert f"{value} ± {expanded}" in client.get(reverse("reports:portal")).content.decode()
    path = tmp_path / "c.pdf"
    path.write_bytes(bytes(certificate.pdf))
    first = " ".join(subprocess.run(["pdftotext", "-l", "1", str(path), "-"], capture_output=True, check=True,
                                    text=True).stdout.split())
    assert value in first and f"± {expanded}" in first and f"PPA x, from FC {ppa_x} ±" in first
