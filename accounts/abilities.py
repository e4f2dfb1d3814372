"""What a user may do, and why not: the one check behind each button and the view it posts to.

Every action has its roles in one table (``accounts.roles.ACTION_ROLES``); the views' decorators and the API take
them from this table, the templates show a button only when its ability is
allowed, and say the ability's reason when the user can act on it (the
calibration is frozen, another reviewer must review it). The services check
the same abilities again inside their transactions.
"""

from dataclasses import dataclass

from accounts.permissions import has_role, held_back, role_required, roles_of
from accounts.roles import ACTION_ROLES, ROLE_WORK


def _who(roles) -> str:
    """Who holds any of ``roles``, in words: "a technician or a signatory"."""
    return " or ".join(("an " if role[0] in "AEIOU" else "a ") + role.lower() for role in roles)


@dataclass(frozen=True)
class Ability:
    """Whether an action is allowed; if not, why, in one sentence (``actionable``: the user can do
    something about it, so the page says it; a matter of role is not shown beside every button)."""

    allowed: bool
    reason: str = ""
    actionable: bool = False

    def __bool__(self) -> bool:
        return self.allowed


ALLOWED = Ability(True)


def refused(reason: str) -> Ability:
    return Ability(False, reason, actionable=True)


def may(user, action: str) -> Ability:
    """The role part of an action; for a role the user is in but whose work is not authorised today (or
    awaits confirmation), the authorisation's reason."""
    if has_role(user, *ACTION_ROLES[action]):
        return ALLOWED
    for role in ACTION_ROLES[action]:
        if user.is_authenticated and role in held_back(user) and role in ROLE_WORK:
            return authorised(user, ROLE_WORK[role])
    return Ability(False, _only(action))


WORK_NAMES = {"reduce": "measure, reduce and submit calibrations", "review": "review calibrations",
              "sign": "sign certificates", "administer": "administer the laboratory's accounts and equipment",
              "audit": "audit the laboratory"}


def authorised(user, work: str) -> Ability:
    """The person's authorisation for ``work`` in force today (ISO/IEC 17025 6.2.5): a role opens the pages,
    a dated authorisation granted by another lab administrator lets them submit, review or sign."""
    from django.utils import timezone

    from accounts.selectors import authorisation_on

    today = timezone.localdate()
    if authorisation_on(user, work, today) is not None:
        return ALLOWED
    from accounts.models import Authorisation

    if Authorisation.objects.filter(user=user, work=work, awaiting_confirmation=True, revoked_on__isnull=True).exists():
        return refused(f"Your authorisation to {WORK_NAMES[work]} awaits a second lab administrator's confirmation "
                       "(four eyes): it holds once confirmed on the staff page.")
    return refused(f"You are not authorised to {WORK_NAMES[work]} on {today:%Y-%m-%d}: a lab administrator "
                   "records the authorisation, with its dates, on the staff page.")


def authorised_for(user, action: str) -> Ability:
    """The authorisation in force today of the work an action's role does ("issue": a signatory's, to sign;
    "revise": a technician's or a signatory's, whichever the user holds), by the one table of roles."""
    roles = [role for role in ACTION_ROLES[action] if role in ROLE_WORK]
    held = [role for role in roles if role in roles_of(user)] or roles
    return authorised(user, ROLE_WORK[held[0]])


def _only(action: str) -> str:
    return f"Only {_who(ACTION_ROLES[action])} may do this."


def roles_context(user) -> dict[str, Ability]:
    """The role abilities for every page (navigation, list and record buttons)."""
    return {action: may(user, action) for action in ACTION_ROLES}


def action_required(action: str):
    """A view for an action's roles (``ACTION_ROLES``): anonymous visitors go to the login page,
    others get a 403 page that says who may do it."""
    return role_required(*ACTION_ROLES[action], reason=_only(action))
