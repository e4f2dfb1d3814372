from django.contrib import admin
from django.core.exceptions import ValidationError

from accounts.models import StaffProfile
from calibration import models, services
from calibration.services import CAMERA_IDENTITY
from equipment.models import Calibrator, CalibratorConfiguration


class ReadOnlyAdmin(admin.ModelAdmin):
    """Stored files and results are records: the admin shows them, never edits them."""

    def has_change_permission(self, request, obj=None):
        return False

    def has_delete_permission(self, request, obj=None):
        return False


class AuditedAdmin(admin.ModelAdmin):
    """A change made in the admin is an audit event too, as it is on the pages, and the services' rules
    refuse it as a form error (never a 500)."""

    def get_form(self, request, obj=None, **kwargs):
        form = super().get_form(request, obj, **kwargs)

        class ServicesRules(form):
            def clean(self):
                cleaned = super().clean()
                if self.instance.pk is not None:
                    before = type(self.instance).objects.get(pk=self.instance.pk)
                    changes = {name: [getattr(before, name, None), cleaned[name]] for name in self.changed_data
                               if name in cleaned}
                    try:
                        services.check_record_change(before, changes)
                    except (services.RecordRefused, services.CalibrationFrozen) as refused:
                        raise ValidationError(str(refused)) from None
                else:
                    try:
                        services.check_record_create(type(self.instance), cleaned)
                    except services.CalibrationFrozen as refused:
                        raise ValidationError(str(refused)) from None
                return cleaned

        return ServicesRules

    def save_model(self, request, obj, form, change):
        """Through the record services, as on the pages (their rules, their audit event)."""
        fields = {name: form.cleaned_data[name] for name in form.changed_data if name in form.cleaned_data}
        if change:
            services.record_update(obj=obj, fields=fields, user=request.user)
        else:
            created = services.record_create(model=type(obj), fields=fields, user=request.user, through="admin")
            obj.pk, obj._state.adding = created.pk, False


@admin.register(StaffProfile)
class StaffProfileAdmin(AuditedAdmin):
    """A signatory's title, as their certificates print it (set by the lab administrator)."""

    list_display = ["user", "title"]


@admin.register(models.Customer)
class CustomerAdmin(AuditedAdmin):
    search_fields = ["name", "contact"]


@admin.register(models.Camera)
class CameraAdmin(AuditedAdmin):
    list_display = ["make", "model", "serial", "customer", "nominal_focal_length_mm"]
    search_fields = ["make", "model", "serial", "customer__name"]

    def get_readonly_fields(self, request, obj=None):
        # issued certificates state the camera's identity (services.CAMERA_IDENTITY)
        if obj is not None and obj.calibrations.filter(status=models.Calibration.Status.ISSUED).exists():
            return CAMERA_IDENTITY
        return ()


@admin.register(Calibrator)
class CalibratorAdmin(AuditedAdmin):
    list_display = ["name", "serial", "location"]


@admin.register(CalibratorConfiguration)
class CalibratorConfigurationAdmin(ReadOnlyAdmin):
    list_display = ["calibrator", "file_name", "sha256", "created_at"]


@admin.register(models.Calibration)
class CalibrationAdmin(AuditedAdmin):
    """The workflow alone moves a calibration's status; once it has left the technician
    it is frozen here as everywhere else."""

    list_display = ["pk", "camera", "status", "calibrated_on"]
    list_filter = ["status"]
    readonly_fields = ["status"]

    def has_change_permission(self, request, obj=None):
        return obj is None or obj.is_editable

    def has_delete_permission(self, request, obj=None):
        return False


@admin.register(models.Plate)
class PlateAdmin(AuditedAdmin):
    list_display = ["label", "calibration", "orientation_deg"]

    def get_readonly_fields(self, request, obj=None):
        return ("calibration",) if obj is not None else ()  # a plate never moves to another calibration

    def has_change_permission(self, request, obj=None):
        return obj is None or obj.calibration.is_editable

    def has_delete_permission(self, request, obj=None):
        return False


@admin.register(models.RTable)
class RTableAdmin(ReadOnlyAdmin):
    list_display = ["file_name", "plate", "diameter", "sha256", "uploaded_at", "superseded_at"]


@admin.register(models.FiducialFile)
class FiducialFileAdmin(ReadOnlyAdmin):
    list_display = ["file_name", "plate", "sha256", "uploaded_at", "superseded_at"]


@admin.register(models.Measurement)
class MeasurementAdmin(ReadOnlyAdmin):
    list_display = ["rtable", "bank", "beta_nominal_deg", "r_mm", "line"]


@admin.register(models.Reduction)
class ReductionAdmin(ReadOnlyAdmin):
    list_display = ["plate", "efl_mm", "cfl_mm", "cfl_criterion", "fit_min_deg", "created_at"]
