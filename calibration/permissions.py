"""Who may use the laboratory's pages and API.

For now one rule: staff (members of a lab group, or superusers) may use the
staff pages and the API; customers and everyone else may not. The roles and
their separation of duties come with the audit issue.
"""

from functools import wraps

from django.contrib.auth.decorators import login_required
from django.core.exceptions import PermissionDenied
from rest_framework.permissions import BasePermission

STAFF_GROUPS = ("Technician", "Reviewer", "Signatory", "Auditor", "Lab administrator")


def is_lab_staff(user) -> bool:
    if not user.is_authenticated:
        return False
    if user.is_superuser:
        return True
    return any(group.name in STAFF_GROUPS for group in user.groups.all())


def staff_required(view):
    @login_required
    @wraps(view)
    def wrapper(request, *args, **kwargs):
        if not is_lab_staff(request.user):
            raise PermissionDenied("These pages are for the laboratory's staff.")
        return view(request, *args, **kwargs)

    return wrapper


class IsLabStaff(BasePermission):
    message = "The API is for the laboratory's staff."

    def has_permission(self, request, view):
        return is_lab_staff(request.user)
