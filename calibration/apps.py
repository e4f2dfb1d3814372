from django.apps import AppConfig


class CalibrationConfig(AppConfig):
    name = "calibration"
    verbose_name = "Calibration"

    def ready(self):
        from calibration import signals, tokens  # noqa: F401 - connect the audit of logins, token revocation
