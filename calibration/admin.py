from django.contrib import admin

from calibration import models


class ReadOnlyAdmin(admin.ModelAdmin):
    """Stored files and results are records: the admin shows them, never edits them."""

    def has_change_permission(self, request, obj=None):
        return False

    def has_delete_permission(self, request, obj=None):
        return False


@admin.register(models.Customer)
class CustomerAdmin(admin.ModelAdmin):
    search_fields = ["name", "contact"]


@admin.register(models.Camera)
class CameraAdmin(admin.ModelAdmin):
    list_display = ["make", "model", "serial", "customer", "nominal_focal_length_mm"]
    search_fields = ["make", "model", "serial", "customer__name"]


@admin.register(models.Calibrator)
class CalibratorAdmin(admin.ModelAdmin):
    list_display = ["name", "serial", "location"]


@admin.register(models.CalibratorConfiguration)
class CalibratorConfigurationAdmin(ReadOnlyAdmin):
    list_display = ["calibrator", "file_name", "sha256", "created_at"]


@admin.register(models.Calibration)
class CalibrationAdmin(admin.ModelAdmin):
    list_display = ["pk", "camera", "status", "calibrated_on"]
    list_filter = ["status"]


@admin.register(models.Plate)
class PlateAdmin(admin.ModelAdmin):
    list_display = ["label", "calibration", "orientation_deg"]


@admin.register(models.RTable)
class RTableAdmin(ReadOnlyAdmin):
    list_display = ["file_name", "plate", "diameter", "sha256", "uploaded_at", "superseded_at"]


@admin.register(models.Measurement)
class MeasurementAdmin(ReadOnlyAdmin):
    list_display = ["rtable", "bank", "beta_nominal_deg", "r_mm", "line"]


@admin.register(models.Reduction)
class ReductionAdmin(ReadOnlyAdmin):
    list_display = ["plate", "efl_mm", "cfl_mm", "cfl_criterion", "fit_min_deg", "created_at"]
