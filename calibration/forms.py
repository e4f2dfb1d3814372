"""Forms: they parse and validate requests; the services do the writing."""

import unicodedata

from django import forms
from django.contrib.auth.forms import AuthenticationForm
from django.contrib.auth.models import User
from django.contrib.auth.validators import UnicodeUsernameValidator
from django.utils import timezone

from accounts.models import Authorisation
from accounts.roles import STAFF_ROLES
from calibration import reduction as core
from calibration.models import Calibration, Camera, Customer, Plate, Specification
from calibration.reduction import MAX_FILE_BYTES, MAX_FILES_PER_UPLOAD
from calibration.reduction.adjustment.stated import CONFIGURATION, stated_by
from equipment.models import Calibrator, Equipment, EquipmentCertificate

# What a certificate file input offers to choose (the content decides: calibration.services.certificate_file_type)
CERTIFICATE_ACCEPT = ".pdf,.png,.jpg,.jpeg,.tif,.tiff,application/pdf,image/png,image/jpeg,image/tiff"


class DateInput(forms.DateInput):
    """A browser's date picker. Its value is always ISO 8601 (YYYY-MM-DD), whatever the locale's format:
    a browser leaves an ``<input type="date">`` empty when it cannot read its value, and the next save
    would write the date empty."""

    input_type = "date"

    def __init__(self, attrs=None):
        super().__init__(attrs, format="%Y-%m-%d")


class Textarea(forms.Textarea):
    """A textarea whose lines end as stored: browsers post a textarea's line breaks as CR LF, so a record
    saved unchanged would otherwise change every multi-line text."""

    def value_from_datadict(self, data, files, name):
        value = super().value_from_datadict(data, files, name)
        return value.replace("\r\n", "\n").replace("\r", "\n") if isinstance(value, str) else value


class CustomerForm(forms.ModelForm):
    class Meta:
        model = Customer
        fields = ["name", "address", "street", "post_code", "city", "country", "contact"]
        widgets = {"address": Textarea(attrs={"rows": 3})}


class CameraForm(forms.ModelForm):
    class Meta:
        model = Camera
        fields = ["customer", "make", "model", "serial", "lens_make", "lens_model", "lens_serial",
                  "nominal_focal_length_mm", "format", "platen_flatness_mm", "platen_flatness_evidence"]
        labels = {"nominal_focal_length_mm": "Nominal focal length (mm)",
                  "platen_flatness_mm": "u(platen flatness) (mm)",
                  "platen_flatness_evidence": "Evidence for it (certificate, study or document, with its date)"}
        help_texts = {"format": "Width x height in mm, e.g. 230 x 230 mm. The certificate states it, and the "
                                "customer's camera-model files (OpenCV, COLMAP, Metashape) need it: without it "
                                "they are not offered."}


class CalibratorForm(forms.ModelForm):
    class Meta:
        model = Calibrator
        fields = ["name", "serial", "location"]


class EquipmentForm(forms.ModelForm):
    class Meta:
        model = Equipment
        fields = ["kind", "name", "serial", "location"]


class EquipmentCertificateForm(forms.ModelForm):
    """A calibration certificate of a comparator or thermometer, with its file as received."""

    file = forms.FileField(label="The certificate's file, as received",
                           help_text="A PDF, or a scan as PNG, JPEG or TIFF; at most 15 MB.",
                           widget=forms.ClearableFileInput(attrs={"accept": CERTIFICATE_ACCEPT}))

    class Meta:
        model = EquipmentCertificate
        fields = ["issuer", "number", "calibrated_on", "calibration_due", "traceability", "repeatability_mm",
                  "scale_ppm", "flatness_mm"]
        widgets = {"calibrated_on": DateInput(),
                   "calibration_due": DateInput(),
                   "traceability": Textarea(attrs={"rows": 2})}
        labels = {"repeatability_mm": "Repeatability u(r) (mm)", "scale_ppm": "u(scale) (ppm)",
                  "flatness_mm": "u(stage flatness) (mm)"}

    def __init__(self, *args, equipment=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.instance.equipment = equipment
        if equipment is not None and equipment.kind != Equipment.Kind.COMPARATOR:
            for name in ("repeatability_mm", "scale_ppm", "flatness_mm"):
                del self.fields[name]


class CalibratorConfigurationForm(forms.Form):
    file = forms.FileField(label="Calibrator file (CSV or XLSX)", allow_empty_file=True,
                           help_text="bank,azimuth_deg,beta_nominal_deg,beta_deg: one row per collimator")
    traceability = forms.CharField(required=False, max_length=500,
                                   help_text="Reference of the calibrator's own calibration")
    calibrated_on = forms.DateField(required=False, widget=DateInput(),
                                    help_text="Date of the calibrator's own calibration")
    calibration_due = forms.DateField(required=False, widget=DateInput(),
                                      help_text="When it falls due: no calibration after it is certified on it")
    certificate_issuer = forms.CharField(required=False, max_length=200, label="Certificate issued by",
                                         help_text="Who calibrated the calibrator")
    certificate_number = forms.CharField(required=False, max_length=100, label="Certificate number")
    certificate_file = forms.FileField(required=False, label="The calibrator's certificate (PDF, or a scan as PNG, "
                                                            "JPEG or TIFF; at most 15 MB)",
                                       widget=forms.ClearableFileInput(attrs={"accept": CERTIFICATE_ACCEPT}),
                                       help_text="Kept as received")
    # the inputs the configuration states, after its certificate (calibration.reduction's INPUTS)
    UNCERTAINTIES = tuple(spec.name for spec in stated_by(CONFIGURATION))

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        for spec in stated_by(CONFIGURATION):
            label = spec.label if spec.label.startswith("u(") else spec.label[:1].upper() + spec.label[1:]
            self.fields[spec.name] = forms.FloatField(
                required=False, min_value=spec.minimum, max_value=spec.maximum, label=f"{label} ({spec.unit})",
                help_text=f"{spec.meaning.rsplit(' (', 1)[0]}; empty: the laboratory's setting")

    def clean(self):
        cleaned = super().clean()
        done, due = cleaned.get("calibrated_on"), cleaned.get("calibration_due")
        if done and due and due < done:
            self.add_error("calibration_due", "The due date is before the calibrator's calibration date.")
        return cleaned

    def clean_file(self):
        file = self.cleaned_data["file"]
        if file.size > MAX_FILE_BYTES:
            raise forms.ValidationError(f"{file.name}: larger than {MAX_FILE_BYTES // 1024} KiB")
        return file


def _exact(value: float) -> str:
    """A number as typed back: the shortest text that reads as the same float (56, 7.5, 56.1234567), so that
    a form saved unchanged stores what it stored."""
    short = f"{value:g}"
    return short if float(short) == value else repr(float(value))


class ResolvingPowerField(forms.Field):
    """Resolving power as typed: one line per field angle, "beta, radial, tangential" (lines/mm)."""

    widget = Textarea(attrs={"rows": 4, "placeholder": "angle, radial, tangential: one line per field angle"})

    def prepare_value(self, value):
        if isinstance(value, list):
            return "\n".join(", ".join(_exact(row[key]) for key in ("beta_deg", "radial_lpmm", "tangential_lpmm"))
                             for row in value)
        return value

    def to_python(self, value):
        rows = []
        for number, line in enumerate((value or "").splitlines(), start=1):
            if not line.strip():
                continue
            cells = [cell.strip() for cell in line.replace(";", ",").split(",")]
            try:
                beta, radial, tangential = (float(cell) for cell in cells)
            except ValueError:
                raise forms.ValidationError(f"Line {number}: give the field angle, the radial and the tangential "
                                            f"resolving power, three numbers; got {line.strip()!r}.") from None
            rows.append({"beta_deg": beta, "radial_lpmm": radial, "tangential_lpmm": tangential})
        return rows


class CalibrationForm(forms.ModelForm):
    resolving_power = ResolvingPowerField(
        required=False, label="Resolving power (lines/mm)",
        help_text="One line per field angle: angle (°), radial, tangential; ascending angles")

    class Meta:
        model = Calibration
        fields = ["camera", "configuration", "comparator", "thermometer", "received_on", "calibrated_on",
                  "temperature_c", "cfl_criterion",
                  "fit_min_deg", "resolving_power", "filter_name", "filter_wedge_arcsec", "magazine",
                  "platen_flatness_um", "shutter", "aperture", "light_source", "notes"]
        labels = {"configuration": "Calibrator configuration", "temperature_c": "Temperature (°C)"}
        widgets = {
            "received_on": DateInput(),
            "calibrated_on": DateInput(),
            "notes": Textarea(attrs={"rows": 3}),
        }

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.fields["camera"].queryset = Camera.objects.select_related("customer")
        self.fields["configuration"].queryset = self.fields["configuration"].queryset.select_related("calibrator")
        if self.instance.pk is None and not self.is_bound:  # a new calibration: the obvious choices made for you
            for name in ("configuration", "comparator", "thermometer"):  # the lab's only one of each
                choices = list(self.fields[name].queryset[:2])
                if len(choices) == 1:
                    self.initial.setdefault(name, choices[0].pk)
            today = timezone.localdate()
            for name in ("received_on", "calibrated_on"):
                self.initial.setdefault(name, today)
        # The parameters of the certified figures: left out, they keep the calibration's (or the default).
        for name in ("cfl_criterion", "fit_min_deg"):
            self.fields[name].required = False

    def clean_cfl_criterion(self):
        return self.cleaned_data["cfl_criterion"] or self.instance.cfl_criterion

    def clean_fit_min_deg(self):
        value = self.cleaned_data["fit_min_deg"]
        return self.instance.fit_min_deg if value is None else value



class PlateForm(forms.ModelForm):
    class Meta:
        model = Plate
        fields = ["label", "orientation_deg", "notes"]
        labels = {"orientation_deg": "Orientation (degrees)"}
        help_texts = {"label": "e.g. 1A; 2B for the check negative with the camera turned 180°"}
        widgets = {"notes": Textarea(attrs={"rows": 2})}

    def __init__(self, *args, calibration=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.calibration = calibration

    def clean_orientation_deg(self):
        value = self.cleaned_data["orientation_deg"]
        if not 0 <= value < 360:
            raise forms.ValidationError("The orientation lies from 0 to less than 360 degrees.")
        return value

    def clean_label(self):
        label = self.cleaned_data["label"].strip()
        if self.calibration and self.calibration.plates.filter(label=label).exists():
            raise forms.ValidationError(f"This calibration already has a plate {label}.")
        return label


class MultipleFileInput(forms.ClearableFileInput):
    allow_multiple_selected = True


class MultipleFileField(forms.FileField):
    """Several files; an empty one passes, so the reader can name it in its own words."""

    widget = MultipleFileInput

    def __init__(self, *args, **kwargs):
        super().__init__(*args, allow_empty_file=True, **kwargs)

    def clean(self, data, initial=None):
        files = data if isinstance(data, (list, tuple)) else [data]
        files = [f for f in files if f]
        if not files:
            raise forms.ValidationError("Choose one or more r-table files.")
        return [super(MultipleFileField, self).clean(f, initial) for f in files]


class ReductionParametersForm(forms.Form):
    fit_min_deg = forms.FloatField(initial=core.DEFAULT_FIT_MIN_DEG, min_value=0.0, max_value=core.MAX_FIT_MIN_DEG,
                                   label="Fit angles from (degrees)")
    cfl_criterion = forms.ChoiceField(choices=list(core.CFL_CRITERION_LABELS.items()),
                                      initial=core.DEFAULT_CFL_CRITERION, label="CFL criterion")


class RTableUploadForm(ReductionParametersForm):
    files = MultipleFileField(label="R-tables (CSV or XLSX)")

    def clean_files(self):
        files = self.cleaned_data["files"]
        if len(files) > MAX_FILES_PER_UPLOAD:
            raise forms.ValidationError(f"At most {MAX_FILES_PER_UPLOAD} files at once; {len(files)} were sent.")
        return files


class AccountInviteForm(forms.Form):
    """A new account's username and e-mail address (a customer user's, or a colleague's): the invitation,
    with its link to choose a password, goes to that address."""

    username = forms.CharField(max_length=150)
    email = forms.EmailField(help_text="The invitation is mailed here, to the invitee alone")

    def clean_username(self):
        """Django's username rules, after the NFKC normalisation Django applies when it saves one
        (so that a fullwidth 'ｔｅｃｈ' is 'tech'); invisible and format characters are refused."""
        typed = self.cleaned_data["username"].strip()
        if any(unicodedata.category(ch) in ("Cf", "Cc", "Co", "Cn", "Zl", "Zp") for ch in typed):
            raise forms.ValidationError("A username may not hold invisible or control characters.")
        username = User.normalize_username(typed)
        UnicodeUsernameValidator()(username)
        scripts = sorted({unicodedata.name(ch, "?").split(" ")[0] for ch in username if ch.isalpha()})
        if len(scripts) > 1:  # 'rеviewer' with a Cyrillic е looks like 'reviewer' and is another account
            raise forms.ValidationError(f"A username may not mix scripts ({', '.join(scripts).lower()}): it would "
                                        "look like another. Use letters of one script.")
        if User.objects.filter(username__iexact=username).exists():
            raise forms.ValidationError(f"The username {username!r} is taken.")
        return username


class StaffInviteForm(AccountInviteForm):
    """A colleague: their name and roles besides."""

    first_name = forms.CharField(max_length=150, required=False)
    last_name = forms.CharField(max_length=150, required=False)
    title = forms.CharField(max_length=100, required=False,
                            help_text="What a signatory's certificates print after their name, e.g. Head of the "
                                      "calibration laboratory; without it, \u201cSignatory\u201d.")
    roles = forms.MultipleChoiceField(choices=[(r, r) for r in STAFF_ROLES], widget=forms.CheckboxSelectMultiple)


class AuthorisationForm(forms.Form):
    """Authorise a colleague for one kind of work, from a day until a last day (or until revoked)."""

    account = forms.ModelChoiceField(queryset=User.objects.none(), label="Person")
    work = forms.ChoiceField(choices=Authorisation.Work.choices)
    valid_from = forms.DateField(label="From", widget=DateInput())
    valid_until = forms.DateField(label="Until (the last day)", required=False,
                                  widget=DateInput(),
                                  help_text="Empty: until revoked")

    def __init__(self, *args, accounts=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.fields["account"].queryset = accounts if accounts is not None else User.objects.none()

    def clean(self):
        cleaned = super().clean()
        start, end = cleaned.get("valid_from"), cleaned.get("valid_until")
        if start and end and end < start:
            self.add_error("valid_until", "The last day is before the first.")
        return cleaned


class SpecificationForm(forms.ModelForm):
    """The customer's limits and the decision rule agreed with them; an empty limit is not judged."""

    class Meta:
        model = Specification
        fields = ["rule", "agreed_with", *Specification.LIMITS]


class LoginForm(AuthenticationForm):
    """Django's login form, which says when logins to the account are slowed username-wide
    (accounts/throttling.py) rather than that the password is wrong."""

    def clean(self):
        try:
            return super().clean()
        except forms.ValidationError:
            if getattr(self.request, "username_wait", 0):
                from accounts.throttling import forget_refused_attempt, username_wait_message

                forget_refused_attempt(self.request, self.cleaned_data.get("username", ""))
                raise forms.ValidationError(username_wait_message(self.request.username_wait), code="slowed") from None
            raise
