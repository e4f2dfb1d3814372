"""Certificates and the workflow through the API. Customers reach only their own issued certificates."""

from django.http import Http404, HttpResponse
from django.shortcuts import get_object_or_404
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter, OpenApiResponse, extend_schema, inline_serializer
from rest_framework import generics, serializers, status
from rest_framework.negotiation import DefaultContentNegotiation
from rest_framework.permissions import BasePermission
from rest_framework.response import Response
from rest_framework.views import APIView

from accounts import reentry
from accounts.permissions import is_lab_staff
from calibration.models import Calibration, ModelCheckDecision
from calibration.reduction.camera_model import FORMATS, MAX_PIXEL_MM, MIN_PIXEL_MM
from reports import selectors, services
from reports.models import Certificate


class IsStaffOrCustomer(BasePermission):
    def has_permission(self, request, view):
        return is_lab_staff(request.user) or hasattr(request.user, "membership")


def _scope(request):
    """The customer whose certificates this request may see, or None for staff."""
    return None if is_lab_staff(request.user) else request.user.membership.customer


class RevisionSerializer(serializers.ModelSerializer):
    status = serializers.SerializerMethodField()
    camera_serial = serializers.CharField(source="snapshot.camera.serial")  # as issued

    class Meta:
        model = Certificate
        fields = ["number", "revision", "calibration", "camera_serial", "issued_at", "sha256", "signatory_role",
                  "reason", "status"]

    def get_status(self, certificate) -> str:
        return "valid" if certificate.is_current else "superseded"


class CertificateList(generics.ListAPIView):
    serializer_class = RevisionSerializer
    permission_classes = [IsStaffOrCustomer]

    def get_queryset(self):
        return selectors.issued_certificates(customer=_scope(self.request))


class CertificateDetail(APIView):
    permission_classes = [IsStaffOrCustomer]

    @extend_schema(responses={200: inline_serializer("CertificateDetail", fields={
        "number": serializers.CharField(), "status": serializers.CharField(),
        "revisions": RevisionSerializer(many=True)})})
    def get(self, request, number: str):
        revisions = list(selectors.issued_certificates(customer=_scope(request)).filter(number=number)
                         .order_by("revision"))
        if not revisions:
            raise Http404("No such certificate")
        current = revisions[-1]
        return Response({"number": number, "status": "valid", "current_revision": current.revision,
                         "revisions": RevisionSerializer(revisions, many=True).data})


class CertificatePdf(APIView):
    permission_classes = [IsStaffOrCustomer]

    @extend_schema(responses={(200, "application/pdf"): OpenApiResponse(description="The stored PDF")})
    def get(self, request, number: str):
        certificate = selectors.certificate_revision(number, request.query_params.get("revision"),
                                                     customer=_scope(request))
        pdf = services.certificate_download(certificate=certificate, user=request.user, via="api")
        response = HttpResponse(pdf, content_type="application/pdf")
        response["Content-Disposition"] = f'attachment; filename="{certificate.number}-rev{certificate.revision}.pdf"'
        return response


class CertificateDcc(APIView):
    """The certificate's Digital Calibration Certificate (PTB DCC 3.3.0, reports/dcc.py) as issued, with the
    laboratory's XML signature (reports/signing.py)."""

    permission_classes = [IsStaffOrCustomer]

    @extend_schema(parameters=[OpenApiParameter("revision", int, required=False)],
                   responses={(200, "application/xml"): OpenApiResponse(description="The DCC (XML)")})
    def get(self, request, number: str):
        from reports import dcc

        certificate = selectors.certificate_revision(number, request.query_params.get("revision"),
                                                     customer=_scope(request))
        document = certificate.dcc  # as issued: signed, the one inside the PDF
        if document is None:  # a revision issued before the DCC was kept: made now, unsigned
            document = dcc.dcc_document(certificate)
            dcc.validate(document)
        response = HttpResponse(document, content_type="application/xml; charset=utf-8")
        name = dcc.file_name(certificate.number, certificate.revision)
        response["Content-Disposition"] = f'attachment; filename="{name}"'
        return response


class _FormatNamesTheFile(DefaultContentNegotiation):
    """``?format=`` names the camera model's file format here, not DRF's renderer: errors are JSON."""

    def select_renderer(self, request, renderers, format_suffix=None):
        return renderers[0], renderers[0].media_type


class CertificateCameraModel(APIView):
    """The certified camera model in the customer's software (a format of calibration.reduction.camera_model's
    FORMATS)."""

    permission_classes = [IsStaffOrCustomer]
    content_negotiation_class = _FormatNamesTheFile

    @extend_schema(
        parameters=[OpenApiParameter("format", str, enum=list(FORMATS), required=True),
                    OpenApiParameter("pixel_mm", {"type": "number", "minimum": MIN_PIXEL_MM, "maximum": MAX_PIXEL_MM},
                                     required=True, description="The pixel size of the scan or digital back (mm), "
                                                                f"{MIN_PIXEL_MM:g} to {MAX_PIXEL_MM:g}, e.g. 0.012"),
                    OpenApiParameter("revision", int, required=False)],
        responses={**{(200, media_type): OpenApiResponse(response=OpenApiTypes.STR, description=(
                       "The camera model file: " + " or ".join(f.description for f in FORMATS.values()
                                                               if f.media_type == media_type)))
                       for media_type in dict.fromkeys(f.media_type for f in FORMATS.values())},
                   400: OpenApiResponse(description="Why there is no model: format, pixel size, no fiducials"),
                   404: OpenApiResponse(description="No such certificate (or not yours)")})
    def get(self, request, number: str):
        certificate = selectors.certificate_revision(number, request.query_params.get("revision"),
                                                     customer=_scope(request))
        target = request.query_params.get("format", "")
        try:
            fit = selectors.camera_model(certificate, target, request.query_params.get("pixel_mm"))
        except ValueError as reason:
            return Response({"detail": f"No camera model: {reason}."}, status=status.HTTP_400_BAD_REQUEST)
        return camera_model_response(certificate, target, fit)


def camera_model_response(certificate, target, fit) -> HttpResponse:
    name, content_type = selectors.camera_model_name(certificate, target), FORMATS[target].media_type
    response = HttpResponse(fit.text, content_type=f"{content_type}; charset=utf-8")
    response["Content-Disposition"] = f'attachment; filename="{name}"'
    response["X-Fit-Max-Px"] = f"{fit.max_px:.3g}"
    return response


STATE = inline_serializer("CalibrationState", fields={
    "id": serializers.IntegerField(), "status": serializers.CharField(),
    "certificate": serializers.CharField(allow_null=True)})


def _state(calibration, certificate=None, code=status.HTTP_200_OK):
    return Response({"id": calibration.pk, "status": calibration.status,
                     "certificate": certificate.number if certificate else None}, status=code)


def _refused(error):
    body = {"detail": str(error)}
    if error.items:  # refused by the readiness list: every blocking item, with how to fix it
        body["blocking"] = [item.to_dict() for item in error.items]
    return Response(body, status=status.HTTP_409_CONFLICT)


class Submit(APIView):
    write_action = "calibration"

    @extend_schema(request=None, responses={200: STATE, 409: OpenApiResponse(description="Not allowed now")})
    def post(self, request, pk: int):
        try:
            calibration = services.calibration_submit(calibration=get_object_or_404(Calibration, pk=pk),
                                                      user=request.user)
        except services.WorkflowError as error:
            return _refused(error)
        return _state(calibration)


class ReviewSerializer(serializers.Serializer):
    accept = serializers.BooleanField()
    comment = serializers.CharField(required=False, allow_blank=True, max_length=2000, default="")


class Review(APIView):
    write_action = "review"

    @extend_schema(request=ReviewSerializer, responses={200: STATE, 409: OpenApiResponse(description="Not allowed")})
    def post(self, request, pk: int):
        serializer = ReviewSerializer(data=request.data)
        serializer.is_valid(raise_exception=True)
        try:
            calibration = services.calibration_review(calibration=get_object_or_404(Calibration, pk=pk),
                                                      user=request.user, **serializer.validated_data)
        except services.WorkflowError as error:
            return _refused(error)
        return _state(calibration)


class DecisionSerializer(serializers.Serializer):
    cause = serializers.CharField(max_length=2000, help_text="What the residuals show")
    decision = serializers.ChoiceField(choices=ModelCheckDecision.Decision.choices)


class ModelCheckDecisionView(APIView):
    """A reviewer's decision on a failed model check (only "issue_scaled" lets the calibration go on)."""

    write_action = "review"

    @extend_schema(request=DecisionSerializer, responses={201: STATE, 409: OpenApiResponse(description="Not allowed")})
    def post(self, request, pk: int):
        serializer = DecisionSerializer(data=request.data)
        serializer.is_valid(raise_exception=True)
        calibration = get_object_or_404(Calibration, pk=pk)
        try:
            services.model_check_decide(calibration=calibration, user=request.user, **serializer.validated_data)
        except services.WorkflowError as error:
            return _refused(error)
        calibration.refresh_from_db()
        return _state(calibration, code=status.HTTP_201_CREATED)


class IssueSerializer(serializers.Serializer):
    password = serializers.CharField(max_length=256, trim_whitespace=False)


class Issue(APIView):
    write_action = "issue"

    @extend_schema(request=IssueSerializer, responses={201: STATE, 409: OpenApiResponse(description="Not allowed")})
    def post(self, request, pk: int):
        serializer = IssueSerializer(data=request.data)
        serializer.is_valid(raise_exception=True)
        calibration = get_object_or_404(Calibration, pk=pk)
        try:
            certificate = services.certificate_issue(calibration=calibration, user=request.user,
                                                     password=serializer.validated_data["password"],
                                                     check_password=reentry.as_login(request))
        except services.WorkflowError as error:
            return _refused(error)
        calibration.refresh_from_db()
        return _state(calibration, certificate, status.HTTP_201_CREATED)


class AmendmentSerializer(serializers.Serializer):
    reason = serializers.CharField(max_length=2000, help_text="What is wrong, and why it is corrected")


REVISION = inline_serializer("OpenedRevision", {
    "calibration": serializers.IntegerField(help_text="The revision: a calibration in progress to correct"),
    "revises": serializers.IntegerField(), "number": serializers.CharField(),
    "amends_revision": serializers.IntegerField()})


class Amendments(APIView):
    """Open a revision of the certificate's calibration to correct it: a draft copy of its plates, files,
    reductions and conditions, which goes through readiness, review and issue again; its certificate is the
    next revision of the number. The issued PDF is not touched."""

    write_action = "revise"

    @extend_schema(request=AmendmentSerializer,
                   responses={201: REVISION, 404: OpenApiResponse(description="No such current certificate"),
                              409: OpenApiResponse(description="Not allowed now")})
    def post(self, request, number: str):
        serializer = AmendmentSerializer(data=request.data)
        serializer.is_valid(raise_exception=True)
        certificate = get_object_or_404(Certificate, number=number, superseded_at__isnull=True)
        try:
            revision = services.amendment_open(certificate=certificate, user=request.user,
                                               reason=serializer.validated_data["reason"])
        except services.WorkflowError as error:
            return _refused(error)
        return Response({"calibration": revision.pk, "revises": certificate.calibration_id, "number": number,
                         "amends_revision": certificate.revision}, status=status.HTTP_201_CREATED)
