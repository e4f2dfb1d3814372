"""What the calibration pages show of a calibration's certificate, without importing the certificates' app.

The certificate logic (the certified figures, readiness, conformity) sits above the records, in ``reports``,
which imports ``calibration`` and never the other way round. The calibration page and the API still show the
certified figures and what stands between a calibration and its certificate: they ask through this hook,
which ``reports`` installs at start-up (reports/apps.py), as the audit log is installed (common/events.py).
With nothing installed, a call refuses rather than showing a page without its figures.
"""

from typing import Protocol

from common.hooks import Hook


class NotCertifiable(Exception):
    """The calibration's plates cannot be adjusted yet; the message says why."""


class Certificates(Protocol):
    def certified_figures(self, calibration) -> dict: ...

    def readiness(self, calibration): ...

    def uncertainty_inputs(self, configuration) -> dict: ...

    def conformity(self, calibration, certified: dict | None, conditions: dict): ...


_installed = Hook("certificates", "reports")
install = _installed.install


def certified_figures(calibration) -> dict:
    """The certified figures of the calibration's plates as they are now (NotCertifiable when they cannot be
    adjusted)."""
    return _installed().certified_figures(calibration)


def readiness(calibration):
    """What stands between the calibration and its certificate: each item blocking or advisory."""
    return _installed().readiness(calibration)


def uncertainty_inputs(configuration) -> dict:
    """The standard uncertainties the adjustment takes for a calibrator configuration: its own, else the
    laboratory's settings."""
    return _installed().uncertainty_inputs(configuration)


def conformity(calibration, certified: dict | None, conditions: dict):
    """The statement of conformity with the customer's specification, by the agreed decision rule."""
    return _installed().conformity(calibration, certified, conditions)
