"""Writes of the staff records: accounts and their roles, authorisations granted, confirmed (four eyes) and
revoked, API tokens. Each service is keyword-only and runs in one transaction with its audit event."""


from django.contrib.auth.models import Group, User
from django.core.exceptions import ValidationError
from django.db import models, transaction
from django.utils import timezone

from accounts import abilities
from accounts.models import ApiToken, Authorisation, StaffProfile
from accounts.roles import LAB_ADMIN, ROLE_WORK, STAFF_ROLES
from accounts.selectors import holders, lasting_administrators, unheld_works
from accounts.tokens import new_token
from common import events
from common.events import EventKind


class AccountUnchanged(Exception):
    """An account saved as it was: nothing is written, no event recorded."""


def token_issue(*, user, address: str = "") -> tuple[ApiToken, str]:
    """A new API token of the user (one per device that asks) and its key, shown once; the login in the
    audit log, with the token's prefix."""
    from accounts.throttling import remember_address

    with transaction.atomic(durable=True):
        token, key = new_token(user)
        remember_address(user.get_username(), address)
        events.record(EventKind.LOGIN, user=user, data={"via": "api-token", "address": address,
                                                        "token": token.prefix})
    return token, key


def token_revoke(*, token: ApiToken, user) -> None:
    with transaction.atomic(durable=True):
        prefix = token.prefix
        token.delete()
        events.record(EventKind.LOGOUT, user=user, data={"via": "api-token", "token": prefix})


def account_create(*, username: str, roles: tuple[str, ...] = (), password: str | None = None, email: str = "",
                   first_name: str = "", last_name: str = "", title: str = "", user=None, invitation=None) -> User:
    """A lab account with its roles (groups) and, for a signatory, the title their certificates print;
    without ``password`` none is usable until one is chosen. ``user`` invites it (None: the command line); the
    work of its roles is granted by ``user`` and holds once a second administrator confirms it.
    ``invitation(account)`` mails the link to choose a password, last in the transaction: when the mail cannot
    be sent it raises, and no account is left behind that nobody was told of."""
    with transaction.atomic():
        account = User.objects.create_user(username, email=email, password=password, first_name=first_name,
                                           last_name=last_name)
        if title or user is not None:
            StaffProfile.objects.create(user=account, title=title, invited_by=user)
        if password is None:
            account.set_unusable_password()
            account.save(update_fields=["password"])
        account.groups.add(*(Group.objects.get_or_create(name=role)[0] for role in roles))
        _authorise_roles(account, roles, (), user)
        events.record(EventKind.RECORD, user=user, obj=account, data={
            "action": "created", "username": username, "roles": list(roles)})
        if invitation is not None:
            invitation(account)
    return account


class AccountRefused(Exception):
    """A change to an account or an authorisation that the rules refuse (the message says which and why)."""


class LastOfItsKind(AccountRefused):
    """The change would leave nobody authorised for a kind of work: it is made only when confirmed."""

    def __init__(self, works: list[str]):
        self.works = works
        names = " and ".join(abilities.WORK_NAMES[work] for work in works)
        super().__init__(f"After this change nobody may {names}: no active colleague would hold an authorisation "
                         "in force for it.")


def _needs_confirmation(work: str, user) -> bool:
    """Four eyes: a grant holds once a second administrator confirms it. Not a grant from the command line
    (``user`` None: the site's operator), nor the first administrator's, granted by the site's superuser when
    the laboratory has none in force."""
    if user is None:
        return False
    return not (user.is_superuser and work == Authorisation.Work.ADMINISTER and not holders(work).exists())


def _grant(account: User, work: str, valid_from, valid_until, user) -> Authorisation:
    record = Authorisation(user=account, work=work, valid_from=valid_from, valid_until=valid_until,
                           granted_by=user if user is not None and user.pk != account.pk else None,
                           awaiting_confirmation=_needs_confirmation(work, user))
    record.full_clean()
    record.save()
    return record


def authorisation_grant(*, account: User, work: str, valid_from, valid_until=None, user) -> Authorisation:
    """Authorise ``account`` for ``work`` from ``valid_from`` until ``valid_until`` (the last day; None: until
    revoked), granted by ``user``: a lab administrator, never for themselves. It holds once a second
    administrator confirms it (``authorisation_confirm``). An audit event.

    Raises
    ------
    AccountRefused
        A grant to oneself, by someone who is not a lab administrator, or to a customer's account.
    django.core.exceptions.ValidationError
        The dates or the work refused (by field).
    """
    if account.pk == user.pk:
        raise AccountRefused("Nobody authorises themselves: another lab administrator grants your authorisation.")
    if not abilities.may(user, "accounts"):
        raise AccountRefused("Only a lab administrator grants authorisations.")
    if hasattr(account, "membership"):
        raise AccountRefused("A customer's account does no work of the laboratory.")
    today = timezone.localdate()
    if valid_from is not None and valid_from < today:  # an authorisation is no record of the past
        raise ValidationError({"valid_from": f"An authorisation starts on the day it is granted or later, not "
                                             f"before ({valid_from:%Y-%m-%d} is before today, {today:%Y-%m-%d})."})
    with transaction.atomic(durable=True):
        record = _grant(account, work, valid_from, valid_until, user)
        events.record(EventKind.RECORD, user=user, obj=record, data={
            "action": "authorised", "username": account.username, "work": work, "valid_from": str(valid_from),
            "valid_until": str(valid_until) if valid_until else None,
            "awaiting_confirmation": record.awaiting_confirmation})
    return record


def _invitation_line(account) -> set[int]:
    """The ids of who invited ``account``, who invited them, and so on (the site's superusers end a line)."""
    line, seen = set(), account
    while seen is not None and not seen.is_superuser:
        profile = StaffProfile.objects.filter(user=seen).select_related("invited_by").first()
        seen = profile.invited_by if profile is not None else None
        if seen is None or seen.pk in line:
            break
        line.add(seen.pk)
    return line


def confirmation_refused(record: Authorisation, user) -> str:
    """Why ``user`` may not confirm the grant ``record`` ("" when they may). The confirmer is a second pair of
    eyes: an active lab administrator in force or the site's superuser, neither the grantee nor the grantor,
    and (a superuser apart) nobody either of them invited nor anyone who invited either of them, at any remove
    (an administrator's puppet accounts confirm nothing)."""
    if not record.awaiting_confirmation or record.revoked_on is not None:
        return "This grant awaits no confirmation."
    if not user.is_active or not (user.is_superuser or abilities.may(user, "accounts")):
        return "Only a lab administrator, or the site's superuser, confirms a grant."
    if user.pk == record.user_id:
        return "Nobody confirms their own authorisation."
    if user.pk == record.granted_by_id:
        return "The one who granted it does not confirm it: a second lab administrator does."
    if user.is_superuser:
        return ""
    mine = _invitation_line(user)
    for party in (record.user, record.granted_by):
        if party is not None and (party.pk in mine or user.pk in _invitation_line(party)):
            return (f"You and {party.username} are in one line of invitations: a lab administrator independent of "
                    "both the grantee and the grantor confirms it (in a laboratory with one, the site's superuser).")
    return ""


def authorisation_confirm(*, authorisation: Authorisation, user) -> Authorisation:
    """Confirm a grant awaiting it: from now it holds on its dates. An audit event.

    Raises
    ------
    AccountRefused
        ``confirmation_refused`` says why (the grant is not touched).
    """
    with transaction.atomic(durable=True):
        record = Authorisation.objects.select_for_update().get(pk=authorisation.pk)
        problem = confirmation_refused(record, user)
        if problem:
            raise AccountRefused(problem)
        record.awaiting_confirmation, record.confirmed_by, record.confirmed_at = False, user, timezone.now()
        record.save(update_fields=["awaiting_confirmation", "confirmed_by", "confirmed_at"])
        events.record(EventKind.RECORD, user=user, obj=record, data={
            "action": "authorisation confirmed", "username": record.user.username, "work": record.work,
            "granted_by": record.granted_by.username if record.granted_by else None})
    _forget_roles(record.user)
    return record


def _forget_roles(account) -> None:
    if hasattr(account, "_lab_roles"):
        del account._lab_roles


def _refuse_unless_held(before: list[str], confirm_last: bool) -> None:
    """Inside the change's transaction, after it: refused (rolled back) when a kind of work held before it is
    held by nobody now, unless the administrator confirmed exactly that."""
    now_unheld = [work for work in unheld_works() if work not in before]
    if now_unheld and not confirm_last:
        raise LastOfItsKind(now_unheld)


def authorisation_revoke(*, authorisation: Authorisation, user, on=None, confirm_last: bool = False) -> Authorisation:
    """End an authorisation from ``on`` (default today: it no longer holds today); the record stays. A grant
    awaiting confirmation is withdrawn the same way.

    Raises
    ------
    LastOfItsKind
        Nobody would then hold that kind of work, and ``confirm_last`` is False (nothing changed).
    """
    if not abilities.may(user, "accounts"):
        raise AccountRefused("Only a lab administrator revokes authorisations.")
    on = on or timezone.localdate()
    with transaction.atomic(durable=True):
        record = Authorisation.objects.select_for_update().get(pk=authorisation.pk)
        if record.revoked_on is not None and record.revoked_on <= on:
            return record
        if record.work == Authorisation.Work.ADMINISTER and record.user_id == user.pk:
            raise AccountRefused("You cannot revoke your own administration; ask another lab administrator.")
        unheld, had_administrator = unheld_works(), lasting_administrators().exists()
        _revoke(record, user, on)
        if had_administrator and not lasting_administrators().exists():
            raise AccountRefused("That would leave the laboratory without an active lab administrator: appoint "
                                 "another first.")
        _refuse_unless_held(unheld, confirm_last)
        events.record(EventKind.RECORD, user=user, obj=record, data={
            "action": "authorisation revoked", "username": record.user.username, "work": record.work,
            "revoked_on": str(on)})
    _forget_roles(record.user)
    return record


def _revoke(record: Authorisation, user, on) -> None:
    """It no longer holds from ``on``: a change of the record, kept in its history (and sealed)."""
    record.revoked_on, record.revoked_by = on, user
    record.save(update_fields=["revoked_on", "revoked_by"])


def _authorise_roles(account: User, added, removed, user) -> None:
    """A role given is its work granted from today by ``user`` (confirmed by a second administrator unless
    ``user`` is None, the command line); a role taken, its authorisations (and grants awaiting confirmation)
    revoked from today."""
    today = timezone.localdate()
    for role in added:
        if role in ROLE_WORK and not Authorisation.objects.filter(
                user=account, work=ROLE_WORK[role], revoked_on__isnull=True, valid_from__lte=today).filter(
                models.Q(valid_until__isnull=True) | models.Q(valid_until__gte=today)).exists():
            _grant(account, ROLE_WORK[role], today, None, user)
    for role in removed:
        if role in ROLE_WORK:
            for record in Authorisation.objects.filter(user=account, work=ROLE_WORK[role], revoked_on__isnull=True):
                _revoke(record, user, today)


def account_update(*, account: User, roles: tuple[str, ...], active: bool, user, title: str | None = None,
                   confirm_last: bool = False) -> User:
    """Give and take an account's staff roles, (de)activate it and, unless ``title`` is None, set the title
    its certificates print, in one transaction with its event. A role given is its work granted, holding once
    a second administrator confirms it.
    A deactivated account cannot log in and its API tokens are revoked; nothing of its work changes.
    Nobody takes the lab administrator role from themselves or deactivates themselves.

    Raises
    ------
    LastOfItsKind
        Nobody would then be authorised for a kind of work held before, and ``confirm_last`` is False.
    """
    unknown = set(roles) - set(STAFF_ROLES)
    if unknown:
        raise AccountRefused(f"Unknown role {sorted(unknown)[0]!r}; the roles are {', '.join(STAFF_ROLES)}.")
    if account.pk == user.pk and (LAB_ADMIN not in roles or not active):
        raise AccountRefused("You cannot take the lab administrator role from yourself or deactivate yourself; "
                             "ask another lab administrator.")
    # ISO/IEC 17025 6.2: nobody authorises themselves; a lab administrator gives roles to others only
    held = set(account.groups.filter(name__in=STAFF_ROLES).values_list("name", flat=True))
    if account.pk == user.pk and set(roles) - held:
        raise AccountRefused(f"You cannot give yourself the role {sorted(set(roles) - held)[0]}; "
                             "another lab administrator authorises you.")
    if account.is_superuser and not user.is_superuser:
        raise AccountRefused("That account is a superuser's, above a lab administrator's: it is not changed here.")
    if title is not None:
        title = " ".join(title.split())
        if len(title) > StaffProfile._meta.get_field("title").max_length:
            raise AccountRefused("A title has at most 100 characters.")
    with transaction.atomic(durable=True):
        # One change of accounts at a time (the lab administrators' group row is the lock): two administrators
        # removing each other at once are served one after the other, and the second is refused below.
        Group.objects.get_or_create(name=LAB_ADMIN)
        Group.objects.select_for_update().get(name=LAB_ADMIN)
        administrators = holders(Authorisation.Work.ADMINISTER)
        if not user.is_superuser and not administrators.filter(pk=user.pk).exists():
            raise AccountRefused("You are no longer an active lab administrator: nothing was changed.")
        had_administrator, unheld = lasting_administrators().exists(), unheld_works()
        account = User.objects.select_for_update().get(pk=account.pk)
        before = sorted(account.groups.filter(name__in=STAFF_ROLES).values_list("name", flat=True))
        profile = StaffProfile.objects.filter(user=account).first()
        if (set(before) == set(roles) and account.is_active == active
                and (title is None or title == (profile.title if profile else ""))):
            raise AccountUnchanged(f"Nothing changed: the account {account.username} is as it was.")
        account.groups.remove(*Group.objects.filter(name__in=set(STAFF_ROLES) - set(roles)))
        account.groups.add(*(Group.objects.get_or_create(name=role)[0] for role in roles))
        _authorise_roles(account, set(roles) - set(before), set(before) - set(roles), user)
        was_active = account.is_active
        if was_active != active:
            account.is_active = active
            account.save(update_fields=["is_active"])
        if not active:
            ApiToken.objects.filter(user=account).delete()
        profile = StaffProfile.objects.filter(user=account).first()
        was_title = profile.title if profile else ""
        title = was_title if title is None else title
        if title != was_title:
            StaffProfile.objects.update_or_create(user=account, defaults={"title": title})
        if had_administrator and not lasting_administrators().exists():
            raise AccountRefused(f"That would leave the laboratory without an active lab administrator: "
                                 f"{account.username} stays one until another is appointed.")
        _refuse_unless_held(unheld, confirm_last)
        _forget_roles(account)
        events.record(EventKind.RECORD, user=user, obj=account, data={
            "action": "account changed", "username": account.username, "roles": [before, sorted(roles)],
            "active": [was_active, active], **({"title": [was_title, title]} if title != was_title else {})})
    return account
