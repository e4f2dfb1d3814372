"""Roles, and the one mechanism that enforces them in every view and API endpoint.

A role is a group; one user may hold several. Reading the lab's records is for every staff role; each
change is an action, and who may do each is one table, ``accounts.roles.ACTION_ROLES`` (a customer reads
their own cameras and issued certificates only, in the portal). A lab administrator's role holds while its
administer authorisation is in force, confirmed by a second one.

Pages use ``role_required``; the API uses ``RolePermission`` with the view's
``write_action``. The services check the workflow roles again.
"""

from functools import wraps

from django.contrib.auth.decorators import login_required
from django.core.exceptions import PermissionDenied
from rest_framework.permissions import SAFE_METHODS, BasePermission

from accounts.roles import (
    ACTION_ROLES,
    AUDITOR,
    CUSTOMER,
    LAB_ADMIN,
    REVIEWER,
    ROLE_WORK,
    SIGNATORY,
    STAFF_ROLES,
    TECHNICIAN,
)

__all__ = ["AUDITOR", "CUSTOMER", "LAB_ADMIN", "REVIEWER", "SIGNATORY", "TECHNICIAN", "STAFF_GROUPS", "has_role",
           "is_lab_staff", "role_required", "roles_of", "staff_required", "RolePermission"]
STAFF_GROUPS = STAFF_ROLES


def roles_of(user) -> frozenset[str]:
    if not user.is_authenticated:
        return frozenset()
    cached = getattr(user, "_lab_roles", None)
    if cached is None:
        cached = frozenset(user.groups.values_list("name", flat=True))
        user._lab_roles_held_back = held_back = _unconfirmed(user, cached)
        user._lab_roles = cached = cached - held_back
    return cached


def held_back(user) -> frozenset[str]:
    """The roles the user is in but that do not hold today (their work is not authorised, or not yet)."""
    roles_of(user)
    return frozenset(getattr(user, "_lab_roles_held_back", ()))


def _unconfirmed(user, roles) -> set[str]:
    """The roles that do not hold (four eyes): one whose work has no authorisation in force today while the
    account has one recorded (awaiting confirmation, withdrawn, revoked, expired or not begun); a lab
    administrator's, unless its administer authorisation is in force. A role without any authorisation
    recorded holds (the pages say its work is not authorised)."""
    works = {ROLE_WORK[role]: role for role in roles if role in ROLE_WORK}
    if not works:
        return set()
    from django.db.models import Q
    from django.utils import timezone

    from accounts.models import Authorisation

    in_force, recorded = set(), set()
    holding = Q(pk__in=Authorisation.objects.in_force(timezone.localdate()).values("pk"))
    for work, holds in Authorisation.objects.filter(user=user, work__in=works).values_list("work", holding):
        recorded.add(work)
        if holds:
            in_force.add(work)
    return {role for work, role in works.items() if work not in in_force and (work in recorded or role == LAB_ADMIN)}


def has_role(user, *roles: str) -> bool:
    return user.is_authenticated and (user.is_superuser or bool(roles_of(user) & set(roles)))


def is_lab_staff(user) -> bool:
    return has_role(user, *STAFF_GROUPS)


def role_required(*roles: str, reason: str = "Your role may not open this page."):
    """A page for these roles: anonymous visitors go to the login page, others get 403 with ``reason``."""

    def decorator(view):
        @login_required
        @wraps(view)
        def wrapper(request, *args, **kwargs):
            if not has_role(request.user, *roles):
                raise PermissionDenied(reason)
            return view(request, *args, **kwargs)

        return wrapper

    return decorator


staff_required = role_required(*STAFF_GROUPS)


class RolePermission(BasePermission):
    """API: reads for every staff role, changes for the roles of the view's ``write_action`` only
    (accounts.roles.ACTION_ROLES); a view that names none takes no change."""

    message = "Your role may not do this."

    def has_permission(self, request, view):
        if request.method in SAFE_METHODS:
            return is_lab_staff(request.user)
        return has_role(request.user, *ACTION_ROLES.get(getattr(view, "write_action", None), ()))
