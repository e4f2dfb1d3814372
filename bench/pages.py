"""Benchmark of the staff pages on a large lab: list pages and upload-to-results.

    .venv/bin/python bench/pages.py [--database-url URL] [--cameras 10000] [--plates 100000] [--repeat 30]
    .venv/bin/python bench/pages.py --smoke     # 100 cameras, 500 plates, 3 repeats: seconds

Seeds a scratch database (default: SQLite at bench/out/bench.sqlite3, made
anew) with ``seed_lab``, then times in-process requests through Django's
test client, as a technician authorised through the services: the median of
each list page (each must answer 200), and of upload-to-results for one plate
(POST both r-tables with the form's one-time token, the reduction, and the
plate page that follows, which must show the seed plate's CFL 153.368 mm).
Run by hand, never by the test suite.
"""

import argparse
import statistics
import time

from scratch import ROOT, default_url, parse, scratch_django, staff


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database-url", default=default_url("bench.sqlite3"))
    parser.add_argument("--cameras", type=int, default=10_000)
    parser.add_argument("--plates", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=30)
    options = parse(parser, cameras=100, plates=500, repeat=3)

    scratch_django(options.database_url)
    from django.conf import settings
    from django.core.files.uploadedfile import SimpleUploadedFile
    from django.core.management import call_command
    from django.test import Client
    from django.urls import reverse

    from accounts.roles import TECHNICIAN
    from calibration.models import Plate
    from common import once

    started = time.perf_counter()
    call_command("seed_lab", cameras=options.cameras, plates=options.plates)
    print(f"seeded in {time.perf_counter() - started:.1f} s on {settings.DATABASES['default']['ENGINE']}")

    user = staff("bench", TECHNICIAN, password="unused-bench-password")
    client = Client()
    client.force_login(user)

    def median_ms(make_request, repeat):
        make_request()  # warm
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            response = make_request()
            times.append((time.perf_counter() - t0) * 1000)
            assert response.status_code == 200, response.status_code
        return statistics.median(times), max(times)

    pages = {
        "dashboard": reverse("dashboard"),
        "customers": reverse("calibration:customers"),
        "customers, search": reverse("calibration:customers") + "?q=00042",
        "cameras": reverse("calibration:cameras"),
        "cameras, sorted by customer": reverse("calibration:cameras") + "?sort=-customer",
        "cameras, page 200": reverse("calibration:cameras") + "?page=200",
        "calibrators": reverse("calibration:calibrators"),
        "calibrations": reverse("calibration:calibrations"),
        "calibrations, in progress": reverse("calibration:calibrations") + "?status=in_progress",
        "calibrations, search": reverse("calibration:calibrations") + "?q=SC0000420",
        "camera history": None,
        "API cameras": reverse("api-cameras"),
        "API calibrations": reverse("api-calibrations"),
    }
    plate = Plate.objects.order_by("-id").first()
    pages["camera history"] = reverse("calibration:camera", args=[plate.calibration.camera_id])
    print(f"{'page':<32} {'median ms':>10} {'max ms':>8}")
    for name, url in pages.items():
        median, worst = median_ms(lambda url=url: client.get(url), options.repeat)
        print(f"{name:<32} {median:>10.1f} {worst:>8.1f}")

    seed = ROOT / "calibration" / "demo" / "seed-plate-1A"
    files = [(name, (seed / name).read_bytes()) for name in ("I-II.csv", "III-IV.csv")]
    fresh = iter(Plate.objects.filter(rtables__isnull=True, calibration__status="in_progress")
                 .order_by("id")[: options.repeat + 1])

    def upload_to_results():
        target = next(fresh)
        response = client.post(reverse("calibration:plate-upload", args=[target.pk]), {
            "files": [SimpleUploadedFile(name, content, "text/csv") for name, content in files],
            "fit_min_deg": "20", "cfl_criterion": "balanced", once.FIELD: once.new_token(),
        })
        assert response.status_code == 302, response.status_code
        page = client.get(response["Location"])
        assert b"Stored 2 r-tables and reduced the plate" in page.content, page.content.decode()[:2000]
        assert b"153.368" in page.content
        return page

    median, worst = median_ms(upload_to_results, options.repeat)
    print(f"{'upload-to-results (one plate)':<32} {median:>10.1f} {worst:>8.1f}")


if __name__ == "__main__":
    main()
