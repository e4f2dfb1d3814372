"""Benchmark of drafts typeset ahead (#31, 13): the reviewer's first preview, cold and typeset ahead.

    .venv/bin/python bench/drafts_ahead.py [--calibrations 5] [--database-url URL]
    .venv/bin/python bench/drafts_ahead.py --smoke     # 1 calibration: seconds

Builds a scratch database (default SQLite at bench/out/drafts.sqlite3) with the demo laboratory, then for
each of ``--calibrations`` two-plate calibrations (the paper's 1A and 2B, a camera of their own so that no
two drafts are the same document; made through the services, ``scratch.demo_calibration``): the plates
uploaded (not ready: the seed's model check fails, nothing typeset), the reviewer's decision (ready: its
draft is queued, reports/drafts.py), the background job timed until the draft is in the cache, then the
reviewer's first preview timed; and, the cache cleared, the same preview cold, as it was before drafts
were typeset ahead. Medians and maxima. Run by hand, never by the tests.
"""

import argparse
import statistics
import time

from scratch import default_url, demo_calibration, parse, scratch_django


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database-url", default=default_url("drafts.sqlite3"))
    parser.add_argument("--calibrations", type=int, default=5)
    options = parse(parser, calibrations=1)
    scratch_django(options.database_url)
    from django.conf import settings
    from django.contrib.auth.models import User
    from django.core.cache import cache
    from django.core.management import call_command
    from django.test import Client
    from django.urls import reverse

    from calibration.models import Calibration
    from reports import drafts, services

    settings.DRAFTS_AHEAD = True
    call_command("load_demo", verbosity=0)
    drafts.wait()
    template = Calibration.objects.filter(status="in_progress").first()
    tech, reviewer = User.objects.get(username="tech"), User.objects.get(username="reviewer")
    staff = Client()
    staff.force_login(reviewer)
    job, ahead, cold = [], [], []
    for index in range(options.calibrations):
        fresh = demo_calibration(template, f"DRAFT-{index + 1}", tech)  # dated and equipped as the demo's
        assert not drafts.typeset(fresh)
        services.model_check_decide(calibration=fresh, user=reviewer, decision="issue_scaled",
                                    cause="The diameters differ beyond the 2-theta term (bench).")
        t0 = time.perf_counter()
        drafts.wait()  # the job queued by the decision, until its draft is in the cache
        job.append(time.perf_counter() - t0)
        assert drafts.typeset(fresh), "the decision left it unready: nothing was typeset ahead"
        preview = reverse("reports:preview", args=[fresh.pk])
        t0 = time.perf_counter()
        assert staff.get(preview).status_code == 200
        ahead.append(time.perf_counter() - t0)
        cache.clear()  # as before #31, 13: nobody typeset it
        t0 = time.perf_counter()
        assert staff.get(preview).status_code == 200
        cold.append(time.perf_counter() - t0)
    for name, times in (("background job (decision committed -> draft cached)", job),
                        ("first preview, typeset ahead", ahead), ("first preview, cold", cold)):
        print(f"{name}: median {statistics.median(times):.2f} s, max {max(times):.2f} s "
              f"({len(times)} calibrations)")


if __name__ == "__main__":
    main()
