"""One drawing at a time per process: matplotlib's figures and WeasyPrint's PDFs.

Neither library may run in two threads of one process at once. matplotlib's style (``rc_context``) is
global, so a thread that leaves it restores another's mid-drawing; WeasyPrint's Pango, Fontconfig and
HarfBuzz objects (the shared ``FontConfiguration``) are not thread-safe, and two PDFs typeset at once
corrupt the process's memory ("GLib: corrupted double-linked list", then SIGABRT or SIGSEGV). Threads do
meet here: drafts are typeset ahead in a background thread (``reports/drafts.py``) beside the request
that draws a page or issues a certificate, and ``runserver`` serves requests in threads. Processes
(gunicorn's workers) still draw in parallel.
"""

import threading

DRAWING = threading.RLock()  # re-entrant: a certificate's PDF is typeset from figures drawn under it
