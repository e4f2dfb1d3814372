"""The numerical core imports numpy, never Django."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import sys

class NoDjango:
    def find_spec(self, name, path=None, target=None):
        if name == "django" or name.startswith("django."):
            raise ImportError(f"Django is absent here, yet {name} was imported")
        return None

sys.meta_path.insert(0, NoDjango())
from calibration.reduction import read_calibrator, read_rtable, reduce_plate

seed = "calibration/demo/seed-plate-1A/"
calibrator = read_calibrator(seed + "calibrator.csv")
tables = [read_rtable(seed + name, calibrator) for name in ("I-II.csv", "III-IV.csv")]
result = reduce_plate(calibrator, tables)
loaded = sorted(m for m in sys.modules if m == "django" or m.startswith("django."))
assert not loaded, loaded
print(f"{result.cfl_mm:.3f}")
"""


def test_reduction_package_runs_with_django_absent():
    done = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "153.292"
