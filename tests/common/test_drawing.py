"""One drawing at a time per process (common/drawing.py): a draft typeset ahead in its background thread
never meets a request's PDF or figure inside WeasyPrint or matplotlib.

Two threads are started at once on the project's own code (``reports.pdf._pdf``, ``calibration.plots``); the
library's entry point is wrapped by a spy that waits, at most ``MEET_S``, for the other thread to be inside
too. Without the lock both are inside and meet (before the lock, ``bench/drafts_ahead.py`` died of SIGABRT
or SIGSEGV in one run of three: "GLib: corrupted double-linked list"); with it each waits alone.
"""

import threading

import numpy as np
import weasyprint

from calibration import plots
from reports import pdf
from tests.calibration.test_plots import random_plate

MEET_S = 1.0


def met_inside(monkeypatch, owner, name, run, threads=2) -> list[bool]:
    """Run ``run`` in ``threads`` threads at once; for each entry into ``owner.name``, whether it met another."""
    barrier, met, real = threading.Barrier(threads, timeout=MEET_S), [], getattr(owner, name)

    def spy(*args, **kwargs):
        try:
            barrier.wait()
            met.append(True)
        except threading.BrokenBarrierError:
            met.append(False)
        return real(*args, **kwargs)

    monkeypatch.setattr(owner, name, spy)
    errors = []

    def guarded():
        try:
            run()
        except Exception as error:  # noqa: BLE001 - reported by the test, not lost in its thread
            errors.append(error)

    workers = [threading.Thread(target=guarded, daemon=True) for _ in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(60)  # a thread waiting for itself (a lock taken twice) fails here rather than hangs
    assert not any(worker.is_alive() for worker in workers) and not errors
    return met


def test_two_pdfs_are_never_typeset_at_once(monkeypatch):
    made = []
    met = met_inside(monkeypatch, weasyprint.HTML, "write_pdf",
                     lambda: made.append(pdf._pdf("<p>Certificate</p>")))
    assert met == [False, False]
    assert len(made) == 2 and all(document.startswith(b"%PDF") for document in made)


def test_two_figures_are_never_drawn_at_once(monkeypatch, seed_calibrator):
    diameter = random_plate(np.random.default_rng(7), seed_calibrator)["diameters"][0]
    alone = plots.figure5_svg(diameter)
    drawn = []
    met = met_inside(monkeypatch, plots, "rc_context", lambda: drawn.append(plots.figure5_svg(diameter)))
    assert not any(met) and len(met) == 4  # each figure: drawn in its style, then written in it
    assert drawn == [alone, alone]


def test_a_thread_that_holds_the_lock_takes_it_again():
    """Re-entrant: a figure is written (``_svg``) inside the style it is drawn in, both under the lock, and a
    thread that holds it never waits for itself (a plain lock would hang here: the thread is given 60 s)."""
    from common.drawing import DRAWING

    made = []

    def nested():
        with DRAWING:
            made.append(pdf._pdf("<p>Certificate</p>"))

    thread = threading.Thread(target=nested, daemon=True)
    thread.start()
    thread.join(60)
    assert not thread.is_alive() and made[0].startswith(b"%PDF")
