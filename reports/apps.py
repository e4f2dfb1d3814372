from django.apps import AppConfig


class ReportsConfig(AppConfig):
    """Certificates: review, issue, PDF rendering and verification (a later issue)."""

    name = "reports"
    verbose_name = "Reports"
