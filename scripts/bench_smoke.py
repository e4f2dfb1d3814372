"""Every bench of bench/ at smoke size (``make bench-smoke``): each ``bench/NAME.py --smoke``, one after the other.

A bench is a file of bench/; each runs with ``--smoke`` unless it is named below with the bench that covers it,
so a new bench is run (or fails for want of ``--smoke``) without a line here. Prints each bench's wall time;
exits 1 when any bench fails (an assertion, a lost upload, a 500: each bench exits non-zero) and names them.
A bench whose standard error says that a native library saw its memory corrupted (GLib's, Pango's warnings:
two PDFs typeset at once, common/drawing.py) fails too, though it exited 0: the next run may die of it.
"""

import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Files of bench/ that are not run themselves, and what runs them.
COVERED = {
    "scratch.py": "the module every bench imports (its scratch database, sizes, staff, PostgreSQL server)",
    "locustfile.py": "the load that load.py --smoke runs with locust",
}
NATIVE_ALARM = re.compile(r"\b(?:GLib|GLib-GObject|Pango|HarfBuzz|Fontconfig)-(?:WARNING|CRITICAL|ERROR)\b")


def main():
    benches = sorted(path.name for path in (ROOT / "bench").glob("*.py"))
    stale = sorted(set(COVERED) - set(benches))
    if stale:
        sys.exit(f"scripts/bench_smoke.py names files bench/ no longer has: {', '.join(stale)}")
    times, failed = {}, []
    for name in benches:
        if name in COVERED:
            print(f"::: bench/{name}: run through {COVERED[name]}")
            continue
        print(f"::: bench/{name} --smoke", flush=True)
        started = time.monotonic()
        done = subprocess.run([sys.executable, f"bench/{name}", "--smoke"], cwd=ROOT, stderr=subprocess.PIPE,
                              text=True, errors="replace")
        times[name] = time.monotonic() - started
        sys.stderr.write(done.stderr)
        alarms = NATIVE_ALARM.findall(done.stderr)
        if done.returncode:
            failed.append(f"{name} (exit {done.returncode})")
        elif alarms:
            failed.append(f"{name} ({len(alarms)} warnings of a native library: {alarms[0]})")
        passed = not done.returncode and not alarms
        print(f"::: bench/{name} --smoke {'passed' if passed else 'FAILED'} in {times[name]:.0f} s", flush=True)
    print("\nbench smoke runs:\n" + "\n".join(f"  {name:<18} {seconds:6.0f} s" for name, seconds in times.items())
          + f"\n  {'in all':<18} {sum(times.values()):6.0f} s")
    if failed:
        sys.exit(f"failed: {', '.join(failed)}")


if __name__ == "__main__":
    main()
