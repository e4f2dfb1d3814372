"""Reads of certificates, scoped: a customer only ever reaches their own issued ones."""

from django.http import Http404

from calibration.models import Camera
from reports.models import Certificate


def issued_certificates(*, customer=None, camera=None):
    queryset = Certificate.objects.select_related("calibration", "signatory")
    if customer is not None:
        queryset = queryset.filter(customer=customer)  # the customer it was issued to, never the camera's now
    if camera is not None:
        queryset = queryset.filter(calibration__camera=camera)
    return queryset.order_by("-issued_at", "number", "revision")


def customer_cameras(customer):
    return Camera.objects.filter(customer=customer).order_by("make", "model", "serial")


def certificate_revision(number: str, revision=None, *, customer=None) -> Certificate:
    """One revision (default: the current one) of a certificate; 404 when out of reach."""
    queryset = Certificate.objects.filter(number=number)
    if customer is not None:
        queryset = queryset.filter(customer=customer)
    if revision in (None, ""):
        queryset = queryset.filter(superseded_at__isnull=True)
    else:
        try:
            queryset = queryset.filter(revision=int(revision))
        except ValueError:
            raise Http404("No such revision") from None
    certificate = queryset.first()
    if certificate is None:
        raise Http404("No such certificate")
    return certificate


def calibration_certificates(calibration):
    return calibration.certificates.select_related("signatory").order_by("number", "revision")
