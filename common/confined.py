"""A check of a visitor's file, run in a child process with limits on its CPU time and memory.

A file built to be expensive (a PDF whose objects fan out, a workbook of a million styles) costs the child
its limits and the page an answer "could not be checked", never the server's worker: the child is a new
interpreter (``python -m common.confined``), which sets its own limits before it reads the file, has
no database and no settings, logs nothing, and answers one JSON object on its standard output. What it
runs is named as ``"module:function"``; the function takes the file's bytes and JSON arguments and returns
what ``json`` can write.
"""

import base64
import contextlib
import fcntl
import importlib
import importlib.util
import json
import logging
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CPU_SECONDS = 5
MEMORY_BYTES = 256 * 1024 * 1024
# Checks at once on this machine, whatever the number of server processes (one lock file a slot), so that
# a flood of hostile files costs at most this many cores and children; a check that finds none free within
# QUEUE_SECONDS is not made.
CONCURRENCY = int(os.environ.get("FILE_CHECK_CONCURRENCY", "2"))
QUEUE_SECONDS = 3.0
_SLOTS = Path(tempfile.gettempdir()) / f"lab-file-checks-{os.getuid()}"
_PROJECT = Path(__file__).resolve().parents[1]
_OUT_OF_MEMORY = 3


class Unchecked(Exception):  # noqa: N818 - a verdict, not a fault of the program
    """The check did not finish within its limits: the file could not be checked."""


def run(function: str, data: bytes, *, cpu_seconds: float = CPU_SECONDS, memory_bytes: int = MEMORY_BYTES,
        **arguments):
    """``function(data, **arguments)`` in a confined child; what it returned. Raises Unchecked when the child
    ran out of CPU time or memory, or died."""
    request = json.dumps({"function": function, "data": base64.b64encode(data).decode("ascii"),
                          "arguments": arguments}).encode()
    command = [sys.executable, "-m", "common.confined", str(cpu_seconds), str(memory_bytes)]
    wall = cpu_seconds + 2  # a child that sleeps, or waits for a core, rather than computes
    with _slot():
        try:
            done = subprocess.run(command, input=request, capture_output=True, cwd=_PROJECT, timeout=wall,
                                  env={**os.environ, "PYTHONWARNINGS": "ignore"})
        except subprocess.TimeoutExpired:
            raise Unchecked(f"its check took longer than {wall:g} s") from None
    if done.returncode in (-signal.SIGXCPU, -signal.SIGKILL):
        raise Unchecked(f"its check needed more than {cpu_seconds:g} s of CPU time")
    if done.returncode == _OUT_OF_MEMORY:
        raise Unchecked(f"its check needed more than {memory_bytes // 2**20} MB of memory")
    if done.returncode != 0:
        last = done.stderr.decode(errors="replace").strip().splitlines()[-1:] or ["no message"]
        raise Unchecked(f"its check stopped ({last[0][:200]})")
    return json.loads(done.stdout)


SHEET = "calibration/reduction/sheet.py"
# A workbook's reading: the same limits as every check (read at each call).
WORKBOOK_LIMITS = {"cpu_seconds": CPU_SECONDS, "memory_bytes": MEMORY_BYTES}


def workbook_rows(data: bytes, **limits) -> dict:
    """A workbook's rows read in a confined child (calibration/reduction/sheet.py, ``rows_or_error``), or why
    it could not be read, as the readers take it."""
    try:
        return run(f"{SHEET}:rows_or_error", data, **WORKBOOK_LIMITS, **limits)
    except Unchecked as unchecked:
        return {"error": [1, f"the workbook could not be read within the server's limits ({unchecked}); save "
                             "the r-table alone in a new workbook"]}


@contextlib.contextmanager
def _slot():
    """One of CONCURRENCY lock files, held for the check (a lock ends with its process, so a killed server
    frees its slot); Unchecked when none is free within QUEUE_SECONDS."""
    _SLOTS.mkdir(mode=0o700, exist_ok=True)
    deadline = time.monotonic() + QUEUE_SECONDS
    while True:
        for index in range(max(1, CONCURRENCY)):
            handle = open(_SLOTS / f"slot-{index}", "a")  # noqa: SIM115 - held until the check ends
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            try:
                yield
            finally:
                handle.close()
            return
        if time.monotonic() > deadline:
            raise Unchecked("the server is checking other files; try again in a minute")
        time.sleep(0.05)


def _module(name: str):
    """A module by its name, or by its file (``path/to/file.py``, relative to the project): loaded alone,
    without its package's ``__init__`` (the reduction package's imports numpy and scipy, which a 256 MB
    child cannot hold)."""
    if not name.endswith(".py"):
        return importlib.import_module(name)
    spec = importlib.util.spec_from_file_location(Path(name).stem, _PROJECT / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _child(cpu_seconds: float, memory_bytes: int) -> None:
    """In the child: the function's module and what it names to import first (its ``PRELOAD``: code of ours,
    not the file's doing), then the limits, then the file. Under a limit of its address space, CPython fails an
    import that compiles (a dataclass's methods) with a SystemError rather than a MemoryError."""
    request = json.loads(sys.stdin.buffer.read())
    module, _, name = request["function"].partition(":")
    target = _module(module)
    for needed in getattr(target, "PRELOAD", ()):
        importlib.import_module(needed)
    cpu = max(1, int(cpu_seconds + 0.999))
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))  # SIGXCPU at the soft limit, SIGKILL at the hard
    resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    logging.disable(logging.CRITICAL)  # a hostile file makes libraries log megabytes
    answer, sys.stdout = sys.stdout, sys.stderr  # whatever the function prints is not the answer
    try:
        function = getattr(target, name)
        result = json.dumps(function(base64.b64decode(request["data"]), **request["arguments"]))
    except MemoryError:
        os._exit(_OUT_OF_MEMORY)
    answer.write(result)
    answer.flush()


if __name__ == "__main__":
    _child(float(sys.argv[1]), int(sys.argv[2]))
