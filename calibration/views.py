"""Pages for the laboratory's staff. Thin: a selector or a service, then a template."""

from django.contrib.auth.decorators import login_required
from django.http import Http404
from django.shortcuts import render

from calibration import selectors
from calibration.models import Plate


@login_required
def dashboard(request):
    return render(request, "calibration/dashboard.html", {"calibrations": selectors.calibrations_recent()})


@login_required
def plate_detail(request, pk: int):
    try:
        plate = selectors.plate_detail(pk)
    except Plate.DoesNotExist:
        raise Http404("No such plate") from None
    reduction = selectors.latest_reduction(plate)
    return render(request, "calibration/plate_detail.html", {
        "plate": plate,
        "reduction": reduction,
        "result": reduction.result if reduction else None,
        "rtables": selectors.active_rtables(plate),
    })
