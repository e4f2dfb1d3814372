"""The JSON API, for comparator software that pushes measurements and for scripts.

Same services and selectors as the pages. A refused file answers 400 with
``{"errors": [{"file": ..., "line": ..., "message": ...}]}`` and saves nothing.
"""

from decimal import Decimal

from django.core.exceptions import ValidationError as DjangoValidationError
from django.shortcuts import get_object_or_404
from drf_spectacular.utils import OpenApiResponse, extend_schema, extend_schema_field, inline_serializer
from rest_framework import generics, serializers, status
from rest_framework.authtoken.views import ObtainAuthToken
from rest_framework.exceptions import APIException
from rest_framework.parsers import FormParser, MultiPartParser
from rest_framework.response import Response
from rest_framework.views import APIView

from accounts import services as staff
from accounts.models import ApiToken
from accounts.throttling import forget_refused_attempt, username_wait_message
from accounts.tokens import token_ttl
from calibration import reduction as core
from calibration import selectors, services
from calibration.certificates import NotCertifiable, certified_figures, readiness
from calibration.models import Calibration, Camera, Customer, Plate, Reduction
from calibration.reduction.adjustment.stated import CONFIGURATION, stated_by
from common.clients import client_address
from common.parsers import StrictJSONParser
from equipment.models import Calibrator, finite

ERRORS = inline_serializer("UploadErrors", fields={
    "errors": serializers.ListField(child=inline_serializer("UploadError", fields={
        "file": serializers.CharField(),
        "line": serializers.IntegerField(allow_null=True),
        "message": serializers.CharField(),
    })),
})


class Frozen(APIException):
    status_code = status.HTTP_409_CONFLICT
    default_code = "frozen"


def rejected(errors) -> Response:
    return Response({"errors": [error.as_dict() for error in errors]}, status=status.HTTP_400_BAD_REQUEST)


def invalid_upload(serializer) -> Response:
    """A refused upload form in the uploads' documented shape: one entry per field and message."""
    return Response({"errors": [{"file": field, "line": None, "message": str(message)}
                                for field, messages in serializer.errors.items() for message in messages]},
                    status=status.HTTP_400_BAD_REQUEST)


def uploaded(file) -> services.UploadedFile:
    return services.UploadedFile.received(file)


def reduction_document(reduction: Reduction) -> dict:
    """The core's result document with the stored reduction's identity and parameters."""
    return {
        "id": reduction.pk,
        "plate": reduction.plate_id,
        "created_at": reduction.created_at.isoformat(),
        "parameters": {
            "orientation_deg": reduction.orientation_deg,
            "fit_min_deg": reduction.fit_min_deg,
            "cfl_criterion": reduction.cfl_criterion,
            "calibrator_configuration": reduction.configuration_id,
            "rtables": sorted(reduction.rtables.values_list("pk", flat=True)),
            "reducer_version": reduction.reducer_version,
        },
        **reduction.result,
    }


class TokenView(ObtainAuthToken):
    """POST username and password; answers {"token": ...} for ``Authorization: Token <token>``.

    Throttled like every login: after repeated failures the username is locked
    from that address for a while (429), even for the right password, and slowed
    from addresses it has not used after many failures from several (429, with the wait)."""

    parser_classes = [StrictJSONParser, FormParser, MultiPartParser]

    def post(self, request, *args, **kwargs):
        serializer = self.get_serializer(data=request.data)
        valid = serializer.is_valid()
        if getattr(request, "axes_locked_out", False):
            return Response({"detail": "Too many failed logins: locked for a while."},
                            status=status.HTTP_429_TOO_MANY_REQUESTS)
        if getattr(request, "username_wait", 0):  # the login page's words (accounts/throttling.py)
            forget_refused_attempt(request, str(request.data.get("username", "")))
            return Response({"detail": username_wait_message(request.username_wait)},
                            status=status.HTTP_429_TOO_MANY_REQUESTS)
        if not valid:
            raise serializers.ValidationError(serializer.errors)
        user = serializer.validated_data["user"]
        token, key = staff.token_issue(user=user, address=client_address(request))
        return Response({"token": key, "expires_at": token.created_at + token_ttl()})

    @extend_schema(request=None, responses={204: OpenApiResponse(description="The token is revoked"),
                                            401: OpenApiResponse(description="Not authenticated by a token")})
    def delete(self, request, *args, **kwargs):
        """Revoke the token that authenticated this request."""
        if not isinstance(request.auth, ApiToken):
            return Response({"detail": "Authenticate with the token to revoke it."},
                            status=status.HTTP_401_UNAUTHORIZED)
        staff.token_revoke(token=request.auth, user=request.user)
        return Response(status=status.HTTP_204_NO_CONTENT)


class CustomerSerializer(serializers.ModelSerializer):
    class Meta:
        model = Customer
        fields = ["id", "name", "address", "street", "post_code", "city", "country", "contact"]


@extend_schema_field({"type": "string", "format": "decimal", "pattern": r"^\d{1,4}(\.\d{1,3})?$",
                      "example": "152.400"})
class FocalLengthField(serializers.DecimalField):
    """A focal length in mm, up to 9999.999: the schema's pattern asks for at least one digit (DRF's own
    allows an empty string, which the API then refuses)."""


class CameraSerializer(serializers.ModelSerializer):
    nominal_focal_length_mm = FocalLengthField(max_digits=7, decimal_places=3, min_value=Decimal("0.001"),
                                               help_text="The nominal focal length (mm), e.g. 152.400")

    class Meta:
        model = Camera
        fields = ["id", "customer", "make", "model", "serial", "lens_make", "lens_model", "lens_serial",
                  "nominal_focal_length_mm", "format", "platen_flatness_mm", "platen_flatness_evidence"]


class CollimatorSerializer(serializers.Serializer):
    bank = serializers.CharField()
    azimuth_deg = serializers.FloatField()
    beta_nominal_deg = serializers.FloatField()
    beta_deg = serializers.FloatField()


# What a calibrator's current configuration states of its own calibration (read with the calibrator).
CONFIGURATION_FACTS = ("traceability", "calibrated_on", "calibration_due", "certificate_issuer", "certificate_number",
                       "certificate_sha256")


class CalibratorSerializer(serializers.ModelSerializer):
    file = serializers.FileField(write_only=True, allow_empty_file=True, help_text="The calibrator file (CSV or XLSX)")
    traceability = serializers.CharField(write_only=True, required=False, allow_blank=True, max_length=500,
                                         help_text="Reference of the calibrator's own calibration")
    calibrated_on = serializers.DateField(write_only=True, required=False, allow_null=True,
                                          help_text="Date of the calibrator's own calibration")
    calibration_due = serializers.DateField(write_only=True, required=False, allow_null=True,
                                            help_text="When it falls due: no calibration after it is certified on "
                                                      "this configuration")
    certificate_issuer = serializers.CharField(write_only=True, required=False, allow_blank=True, max_length=200,
                                               help_text="Who calibrated the calibrator")
    certificate_number = serializers.CharField(write_only=True, required=False, allow_blank=True, max_length=100)
    certificate_file = serializers.FileField(write_only=True, required=False,
                                             help_text="The calibrator's own certificate (PDF or scan), kept as "
                                                       "received")
    configuration = serializers.SerializerMethodField()
    collimators = serializers.SerializerMethodField()

    class Meta:
        model = Calibrator
        fields = ["id", "name", "serial", "location", "file", "traceability", "calibrated_on", "calibration_due",
                  "certificate_issuer", "certificate_number", "certificate_file", "configuration", "collimators"]

    def validate(self, data):
        done, due = data.get("calibrated_on"), data.get("calibration_due")
        if done and due and due < done:
            raise serializers.ValidationError({"calibration_due": "The due date is before the calibrator's "
                                                                  "calibration date."})
        return data

    def to_representation(self, calibrator):
        # the traceability and dates are the current configuration's (a new configuration revises them)
        data = super().to_representation(calibrator)
        current = self._current(calibrator)
        for name in CONFIGURATION_FACTS:
            value = getattr(current, name) if current is not None else None
            data[name] = value.isoformat() if hasattr(value, "isoformat") else value
        return data

    def _current(self, calibrator):
        configurations = getattr(calibrator, "configurations_newest_first", None)
        if configurations is None:
            configurations = list(calibrator.configurations.order_by("-created_at", "-id")[:1])
        return configurations[0] if configurations else None

    def get_configuration(self, calibrator) -> int | None:
        current = self._current(calibrator)
        return current.pk if current else None

    def get_collimators(self, calibrator) -> list[dict]:
        current = self._current(calibrator)
        if current is None:
            return []
        return CollimatorSerializer(current.collimators.all(), many=True).data


# The conditions of a calibration, printed on its certificate when they are given.
CONDITIONS = ["resolving_power", "filter_name", "filter_wedge_arcsec", "magazine", "platen_flatness_um", "shutter",
              "aperture", "light_source"]


class CalibrationSerializer(serializers.ModelSerializer):
    calibrator = serializers.PrimaryKeyRelatedField(
        queryset=Calibrator.objects.all(), write_only=True,
        help_text="The calibrator; the calibration uses its current configuration",
    )

    class Meta:
        model = Calibration
        fields = ["id", "camera", "calibrator", "configuration", "comparator", "thermometer", "received_on",
                  "calibrated_on", "temperature_c", "notes", "status", "technician", *CONDITIONS]
        read_only_fields = ["configuration", "status", "technician"]

    def validate_calibrator(self, calibrator):
        configuration = calibrator.configurations.order_by("-created_at", "-id").first()
        if configuration is None:
            raise serializers.ValidationError("This calibrator has no configuration yet.")
        return configuration

    def validate(self, data):
        candidate = Calibration(**{name: data.get(name) for name in ("received_on", "calibrated_on", "temperature_c",
                                                                     "comparator", "thermometer")},
                                resolving_power=data.get("resolving_power") or [])
        try:
            candidate.clean()  # the model's rule, as the page's form applies it
        except DjangoValidationError as error:
            raise serializers.ValidationError(error.message_dict) from None
        if "resolving_power" in data:
            data["resolving_power"] = candidate.resolving_power  # as the model stores it
        return data



class PlateSerializer(serializers.ModelSerializer):
    orientation_deg = serializers.FloatField(default=0.0, min_value=0.0, max_value=359.999999)

    class Meta:
        model = Plate
        fields = ["id", "calibration", "label", "orientation_deg", "notes"]
        read_only_fields = ["calibration"]


class SearchableList(generics.ListCreateAPIView):
    """A list with ``?q=`` search through its selector; the technician creates."""

    write_action = "record"
    selector = None

    def get_queryset(self):
        return self.selector(search=self.request.query_params.get("q", ""))

    def perform_create(self, serializer):
        """The record service writes it (its rules, its audit event); the serializer only validated. What the
        service's rules refuse is a 400 at its field, like the serializer's own."""
        try:
            serializer.instance = self.create_record(dict(serializer.validated_data))
        except DjangoValidationError as error:
            raise serializers.ValidationError(error.message_dict) from None

    def create_record(self, fields: dict):
        return services.record_create(model=self.serializer_class.Meta.model, fields=fields, user=self.request.user,
                                      through="api")


class CustomerList(SearchableList):
    serializer_class = CustomerSerializer
    selector = staticmethod(selectors.customers_list)


class CustomerDetail(generics.RetrieveAPIView):
    serializer_class = CustomerSerializer
    queryset = Customer.objects.all()


class CameraList(SearchableList):
    serializer_class = CameraSerializer
    selector = staticmethod(selectors.cameras_list)


class CameraDetail(generics.RetrieveAPIView):
    serializer_class = CameraSerializer
    queryset = Camera.objects.all()


class CalibratorList(generics.ListCreateAPIView):
    write_action = "calibrator"
    serializer_class = CalibratorSerializer
    parser_classes = [MultiPartParser]  # a file upload: multipart only (the schema offers no other)

    def get_queryset(self):
        return selectors.calibrators_list().prefetch_related(selectors.newest_configuration_prefetch())

    @extend_schema(responses={201: CalibratorSerializer, 400: OpenApiResponse(ERRORS)})
    def post(self, request, *args, **kwargs):
        serializer = self.get_serializer(data=request.data)
        if not serializer.is_valid():
            return invalid_upload(serializer)
        data = serializer.validated_data
        try:
            calibrator = services.calibrator_create(
                fields={"name": data["name"], "serial": data["serial"], "location": data.get("location", "")},
                file=uploaded(data["file"]), traceability=data.get("traceability", ""), user=request.user,
                calibrated_on=data.get("calibrated_on"), calibration_due=data.get("calibration_due"),
                certificate=certificate_of(data), through="api")
        except services.UploadRejected as error:
            return rejected(error.errors)
        except DjangoValidationError as error:
            raise serializers.ValidationError(error.message_dict) from None
        return Response(CalibratorSerializer(calibrator).data, status=status.HTTP_201_CREATED)


class CalibratorDetail(generics.RetrieveAPIView):
    serializer_class = CalibratorSerializer
    queryset = Calibrator.objects.all()


class ConfigurationSerializer(serializers.Serializer):
    file = serializers.FileField(allow_empty_file=True, help_text="The calibrator file (CSV or XLSX)")
    traceability = serializers.CharField(required=False, allow_blank=True, max_length=500, default="")
    calibrated_on = serializers.DateField(required=False, allow_null=True, default=None)
    calibration_due = serializers.DateField(required=False, allow_null=True, default=None)
    certificate_issuer = serializers.CharField(required=False, allow_blank=True, max_length=200, default="")
    certificate_number = serializers.CharField(required=False, allow_blank=True, max_length=100, default="")
    certificate_file = serializers.FileField(required=False)

    validate = CalibratorSerializer.validate

    def get_fields(self):
        """And the inputs a configuration states, as the core declares them (calibration.reduction's INPUTS);
        one left out is the laboratory's setting."""
        fields = super().get_fields()
        for spec in stated_by(CONFIGURATION):
            fields[spec.name] = serializers.FloatField(
                required=False, allow_null=True, default=None, min_value=spec.minimum, max_value=spec.maximum,
                validators=[finite], help_text=f"{spec.meaning}; empty: the laboratory's setting")
        return fields


def certificate_of(data: dict) -> dict:
    """The calibrator's own certificate from an upload's fields (its file kept as received)."""
    found = {"issuer": data.get("certificate_issuer", ""), "number": data.get("certificate_number", "")}
    if data.get("certificate_file") is not None:
        found["file"] = services.UploadedFile.received(data["certificate_file"],
                                                       services.MAX_EQUIPMENT_CERTIFICATE_BYTES)
    return found


class CalibratorConfigurations(generics.GenericAPIView):
    """A new configuration of a calibrator: its revised angles, and its new calibration (traceability,
    ``calibrated_on``, ``calibration_due``). Configurations are never edited; calibrations keep theirs."""

    write_action = "calibrator"
    serializer_class = ConfigurationSerializer
    parser_classes = [MultiPartParser]  # a file upload: multipart only (the schema offers no other)
    queryset = Calibrator.objects.all()

    @extend_schema(responses={201: CalibratorSerializer, 400: OpenApiResponse(ERRORS)})
    def post(self, request, pk: int):
        calibrator = self.get_object()
        serializer = self.get_serializer(data=request.data)
        if not serializer.is_valid():
            return invalid_upload(serializer)
        data = serializer.validated_data
        try:
            services.calibrator_configuration_create(
                calibrator=calibrator, file=uploaded(data["file"]), traceability=data["traceability"],
                calibrated_on=data["calibrated_on"], calibration_due=data["calibration_due"], user=request.user,
                certificate=certificate_of(data),
                uncertainties={spec.name: data[spec.name] for spec in stated_by(CONFIGURATION)})
        except services.UploadRejected as error:
            return rejected(error.errors)
        except DjangoValidationError as error:
            raise serializers.ValidationError(error.message_dict) from None
        return Response(CalibratorSerializer(calibrator).data, status=status.HTTP_201_CREATED)


class CalibrationList(SearchableList):
    write_action = "calibration"
    serializer_class = CalibrationSerializer
    selector = staticmethod(selectors.calibrations_list)

    def create_record(self, fields: dict):
        fields["configuration"] = fields.pop("calibrator")
        return services.calibration_create(fields=fields, technician=self.request.user, user=self.request.user,
                                           through="api")


class CalibrationDetailSerializer(CalibrationSerializer):
    readiness = serializers.SerializerMethodField(
        help_text="What stands between the calibration and its certificate: blocking and advisory items, "
                  "each with its reason and how to fix it")

    class Meta(CalibrationSerializer.Meta):
        fields = [*CalibrationSerializer.Meta.fields, "readiness"]

    @extend_schema_field(inline_serializer("Readiness", {
        "ready": serializers.BooleanField(),
        "blocking": serializers.ListField(child=serializers.DictField()),
        "advisory": serializers.ListField(child=serializers.DictField())}))
    def get_readiness(self, calibration) -> dict:
        return readiness(calibration).to_dict()


class CalibrationDetail(generics.RetrieveAPIView):
    serializer_class = CalibrationDetailSerializer
    queryset = Calibration.objects.all()


class PlateList(generics.ListCreateAPIView):
    write_action = "calibration"
    serializer_class = PlateSerializer

    def calibration(self):
        return get_object_or_404(Calibration, pk=self.kwargs["pk"])

    def get_queryset(self):
        return self.calibration().plates.order_by("label")

    def perform_create(self, serializer):
        calibration = self.calibration()
        try:
            services.check_editable(calibration)
        except services.CalibrationFrozen as error:
            raise Frozen(str(error)) from None
        if calibration.plates.filter(label=serializer.validated_data["label"]).exists():
            raise serializers.ValidationError({"label": [f"This calibration already has a plate "
                                                         f"{serializer.validated_data['label']}."]})
        try:  # the service: its row lock and its audit event, as the page's
            serializer.instance = services.plate_create(calibration=calibration, user=self.request.user,
                                                        **serializer.validated_data)
        except services.CalibrationFrozen as error:
            raise Frozen(str(error)) from None


class PlateDetail(generics.RetrieveAPIView):
    serializer_class = PlateSerializer
    queryset = Plate.objects.all()


class RTableUploadSerializer(serializers.Serializer):
    files = serializers.ListField(child=serializers.FileField(allow_empty_file=True), min_length=1,
                                  max_length=core.MAX_FILES_PER_UPLOAD)
    fit_min_deg = serializers.FloatField(default=core.DEFAULT_FIT_MIN_DEG, min_value=0.0,
                                         max_value=core.MAX_FIT_MIN_DEG)
    cfl_criterion = serializers.ChoiceField(choices=core.CFL_CRITERIA, default=core.DEFAULT_CFL_CRITERION)


class PlateRTables(APIView):
    write_action = "calibration"
    parser_classes = [MultiPartParser]  # a file upload: multipart only (the schema offers no other)

    @extend_schema(
        request=RTableUploadSerializer,
        responses={201: OpenApiResponse(description="The plate's new reduction (the reduce document with id, "
                                                    "created_at and parameters), or reduction null while a "
                                                    "diameter still lacks an r-table or when only the fiducial "
                                                    "file (header point,x_mm,y_mm) was sent; with the plate's "
                                                    "active r-tables and fiducial file"),
                   200: OpenApiResponse(description="Every file is already the plate's, byte for byte: nothing "
                                                    "was stored (detail, unchanged: the file names)"),
                   400: OpenApiResponse(ERRORS)},
    )
    def post(self, request, pk: int):
        plate = get_object_or_404(Plate.objects.select_related("calibration__configuration"), pk=pk)
        serializer = RTableUploadSerializer(data={
            "files": request.FILES.getlist("files"),
            **{key: request.data[key] for key in ("fit_min_deg", "cfl_criterion") if key in request.data},
        })
        if not serializer.is_valid():
            return invalid_upload(serializer)
        data = serializer.validated_data
        try:
            reduction = services.rtables_upload(
                plate=plate, files=[uploaded(f) for f in data["files"]], user=request.user,
                fit_min_deg=data["fit_min_deg"], cfl_criterion=data["cfl_criterion"],
            )
        except services.UploadRejected as error:
            return rejected(error.errors)
        except services.CalibrationFrozen as error:
            raise Frozen(str(error)) from None
        except services.NothingChanged as unchanged:
            return Response({"detail": str(unchanged), "unchanged": unchanged.names}, status=status.HTTP_200_OK)
        stored = {
            "rtables": [{"id": r.pk, "diameter": r.diameter, "file_name": r.file_name, "sha256": r.sha256}
                        for r in selectors.active_rtables(plate)],
            "fiducials": None if (f := selectors.active_fiducial_file(plate)) is None else
            {"id": f.pk, "file_name": f.file_name, "sha256": f.sha256},
        }
        if reduction is None:
            return Response({"reduction": None, **stored}, status=status.HTTP_201_CREATED)
        return Response({**reduction_document(reduction), **stored}, status=status.HTTP_201_CREATED)


class PlateReduction(APIView):
    @extend_schema(responses={200: OpenApiResponse(description="The latest reduction of the plate"),
                              404: OpenApiResponse(description="No such plate, or no reduction yet")})
    def get(self, request, pk: int):
        plate = get_object_or_404(Plate, pk=pk)
        reduction = selectors.latest_reduction(plate)
        if reduction is None:
            return Response({"detail": "This plate has no reduction yet."}, status=status.HTTP_404_NOT_FOUND)
        return Response(reduction_document(reduction))


class CalibrationCertified(APIView):
    @extend_schema(responses={200: OpenApiResponse(description="The certified figures: the adjustment of all the "
                                                               "calibration's plates (manage.py certify --json)"),
                              404: OpenApiResponse(description="No such calibration, or a plate without its "
                                                               "reduction")})
    def get(self, request, pk: int):
        calibration = get_object_or_404(Calibration.objects.select_related("configuration"), pk=pk)
        try:
            return Response(certified_figures(calibration))
        except NotCertifiable as reason:
            return Response({"detail": f"Not certifiable yet: {reason}."}, status=status.HTTP_404_NOT_FOUND)

