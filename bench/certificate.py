"""Benchmark of certificates: rendering a two-plate certificate, and downloading an issued one.

    .venv/bin/python bench/certificate.py [--repeat 10] [--issues 5] [--database-url URL]
    .venv/bin/python bench/certificate.py --smoke     # 2 repeats, 1 issue: seconds

Builds a scratch database (default SQLite at bench/out/certificate.sqlite3)
with the demo's two-plate calibration (1A and 2B of the seed plate, with their
fiducial files, and the conditions with resolving power: every section), renders
it once (the calibration adjustment and the figures, as at the first
preview), then times ``render_certificate``; then, for each of ``--issues``
calibrations of the same two plates uploaded anew through the services
(``scratch.demo_calibration``), the first preview (nobody
has looked at it) and a second one (cached), the acceptance in review (which
prepares a certificate: the stored adjustment and the figures) and the issue
(medians), and of the issue the signing alone (the DCC built and signed, attached
inside the PDF, the PDF signed PAdES: reports/signing.py); the download of the stored PDF through Django's
test client, and the camera models (OpenCV, COLMAP, Metashape) of the issued
certificate. Run by hand, never by the test suite.
"""

import argparse
import statistics
import time

from scratch import default_url, demo_calibration, demo_signer, parse, scratch_django


def median_ms(work, repeat):
    work()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        work()
        times.append((time.perf_counter() - t0) * 1000)
    return statistics.median(times), max(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database-url", default=default_url("certificate.sqlite3"))
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--issues", type=int, default=5, help="calibrations previewed and issued")
    options = parse(parser, repeat=2, issues=1)
    demo_signer()
    scratch_django(options.database_url)
    from django.conf import settings
    from django.contrib.auth.models import User
    from django.core.management import call_command
    from django.test import Client
    from django.urls import reverse
    from django.utils import timezone

    from calibration import services as lab
    from calibration.models import Plate
    from reports import services
    from reports.management.commands.load_demo import DEMO_PASSWORD
    from reports.pdf import render_certificate

    settings.DRAFTS_AHEAD = False  # the first preview timed cold, as nobody typeset it ahead (bench/drafts_ahead.py)
    call_command("load_demo", verbosity=0)
    draft = Plate.objects.filter(calibration__status="in_progress").first().calibration  # plates 1A and 2B
    tech, reviewer, signatory = (User.objects.get(username=n) for n in ("tech", "reviewer", "signatory"))
    lab.record_update(obj=draft, user=tech, fields={
        "resolving_power": [{"beta_deg": b, "radial_lpmm": r, "tangential_lpmm": t}
                            for b, r, t in ((0.0, 56, 56), (15.0, 50, 45), (30.0, 40, 32), (40.0, 30, 25))],
        "filter_name": "Wratten 12", "filter_wedge_arcsec": 4.0, "magazine": "M-7", "platen_flatness_um": 5.0,
        "shutter": "Aerotop 2", "aperture": "f/5.6", "light_source": "tungsten, 3200 K"})

    t0 = time.perf_counter()
    render_certificate(calibration=draft, number=None, revision=0, issued_at=timezone.now(), signatory=signatory,
                       signatory_role="Signatory", draft=True)
    print(f"first render, with the calibration adjustment and the figures: {time.perf_counter() - t0:.2f} s")
    median, worst = median_ms(lambda: render_certificate(
        calibration=draft, number="CAL-2026-9999", revision=0, issued_at=timezone.now(), signatory=signatory,
        signatory_role="Signatory"), options.repeat)
    print(f"render a two-plate certificate: median {median:.0f} ms, max {worst:.0f} ms")

    # Calibrations whose plates nobody has previewed: each is previewed (typeset for the first time, then from
    # the cache), reviewed (the acceptance prepares the certificate) and issued, as a day's work goes.
    staff = Client()
    staff.force_login(reviewer)
    first, cached, accepted, issued = [], [], [], []
    for index in range(options.issues):
        fresh = demo_calibration(draft, f"BENCH-{index + 1}", tech)  # a camera of its own: no draft is another's
        preview = reverse("reports:preview", args=[fresh.pk])
        t0 = time.perf_counter()
        assert staff.get(preview).status_code == 200
        first.append((time.perf_counter() - t0) * 1000)
        t0 = time.perf_counter()
        assert staff.get(preview).status_code == 200
        cached.append((time.perf_counter() - t0) * 1000)
        services.model_check_decide(calibration=fresh, user=reviewer, decision="issue_scaled",
                                    cause="The diameters differ beyond the 2-theta term (bench).")
        services.calibration_submit(calibration=fresh, user=tech)
        t0 = time.perf_counter()
        services.calibration_review(calibration=fresh, user=reviewer, accept=True)
        accepted.append((time.perf_counter() - t0) * 1000)
        t0 = time.perf_counter()
        certificate = services.certificate_issue(calibration=fresh, user=signatory, password=DEMO_PASSWORD)
        issued.append((time.perf_counter() - t0) * 1000)
    n = options.issues
    print(f"first preview of a calibration nobody has looked at (typesetting), {n} calibrations: "
          f"median {statistics.median(first):.0f} ms, max {max(first):.0f} ms")
    print(f"preview again, nothing changed (from the cache): median {statistics.median(cached):.0f} ms, "
          f"max {max(cached):.0f} ms ({statistics.median(cached) / statistics.median(first):.0%} of the first)")
    print(f"accept in review, with the certificate prepared (print figures): median "
          f"{statistics.median(accepted):.0f} ms")
    passwords = []
    for _ in range(5):
        t0 = time.perf_counter()
        signatory.check_password(DEMO_PASSWORD)
        passwords.append((time.perf_counter() - t0) * 1000)
    print(f"issue (sign, number, render, store), {n} calibrations: median {statistics.median(issued):.0f} ms, "
          f"max {max(issued):.0f} ms, of which the password check ({signatory.password.split('$')[0]}) "
          f"{statistics.median(passwords):.0f} ms")
    from reports import dcc, signing

    unsealed = render_certificate(calibration=fresh, number=certificate.number, revision=0,
                                  issued_at=certificate.issued_at, signatory=signatory, signatory_role="Signatory")

    def seal():
        signing.seal(unsealed, dcc.dcc_document(certificate), number=certificate.number, revision=0,
                     issued_at=certificate.issued_at)

    median, worst = median_ms(seal, options.repeat)
    level = "B-T, timestamped and the signed PDF checked" if signing.timestamper() is not None else "B-B"
    print(f"of an issue, the DCC built and signed, attached, and the PDF signed PAdES-{level} "
          f"({signing.credentials().subject}): median {median:.0f} ms, max {worst:.0f} ms")
    customer = Client()
    customer.force_login(User.objects.get(username="customer"))
    url = reverse("reports:portal-pdf", args=[certificate.number])
    assert customer.get(url).content.startswith(b"%PDF")
    median, worst = median_ms(lambda: customer.get(url), options.repeat * 10)
    print(f"download an issued PDF ({len(bytes(certificate.pdf))} bytes): median {median:.1f} ms, max {worst:.1f} ms")
    demo = type(certificate).objects.order_by("issued_at").first()  # the demo's, with fiducial files
    assert demo.certified.result["fiducials"] is not None
    for target in ("opencv", "colmap", "metashape"):
        url = reverse("reports:portal-camera-model", args=[demo.number]) + f"?format={target}&pixel_mm=0.012"
        median, worst = median_ms(lambda url=url: customer.get(url), options.repeat)
        print(f"camera model for {target} (fit over the format, 12 um pixels): median {median:.1f} ms, "
              f"max {worst:.1f} ms; fit largest residual {customer.get(url)['X-Fit-Max-Px']} px")


if __name__ == "__main__":
    main()
