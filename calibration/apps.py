from django.apps import AppConfig


class CalibrationConfig(AppConfig):
    name = "calibration"
    verbose_name = "Calibration"

    def ready(self):
        from django.conf import settings

        from calibration.reduction import readers
        from common import confined

        # an uploaded workbook is read in a confined child, within the limits of every file check
        readers.workbook_reader = confined.workbook_rows
        confined.WORKBOOK_LIMITS.update(cpu_seconds=settings.FILE_CHECK_CPU_SECONDS,
                                        memory_bytes=settings.FILE_CHECK_MEMORY_MB * 2**20)
