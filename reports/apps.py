from django.apps import AppConfig


class ReportsConfig(AppConfig):
    """Certificates: readiness, the certified figures, review, issue, PDF and DCC, verification, the portal."""

    name = "reports"
    verbose_name = "Reports"

    def ready(self):
        from calibration import certificates
        from reports import certification, conformity, readiness

        certificates.install(_Certificates(certification, readiness, conformity))


class _Certificates:
    """What the calibration pages ask of the certificates (calibration/certificates.py)."""

    def __init__(self, certification, readiness, conformity):
        self.certified_figures = certification.certified_figures
        self.uncertainty_inputs = certification.uncertainty_inputs
        self.readiness = readiness.readiness
        self.conformity = conformity.calibration_conformity
