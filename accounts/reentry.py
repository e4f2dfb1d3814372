"""A password typed again to sign: how it is checked is handed to the service that signs, which takes no request.

A page or the API hands ``as_login(request)``: the password is then checked as a login (django-axes counts a
wrong one and locks signing from the session's address after repeated failures; a right one ends the count),
counted apart from the account's logins (``axes_username``). Without a request (``load_demo``, scripts)
``directly`` checks it against the account.
"""

from collections.abc import Callable

from django.contrib.auth import authenticate

# What django-axes counts a signing password's failures under, apart from the account's logins: failed logins
# from the signatory's address (anyone's, behind the same NAT) never lock signing, nor the reverse.
SIGNING_SUFFIX = " (signing)"


class LockedOut(Exception):
    """Too many wrong passwords from this address: signing is locked for a while."""


PasswordCheck = Callable[[object, str], bool]


def signing_name(username: str) -> str:
    return f"{username}{SIGNING_SUFFIX}"


def axes_username(request, credentials=None):
    """``AXES_USERNAME_CALLABLE``: axes' own choice of the username (the credentials', else the request's form
    field), marked as the signing form's for a password typed to sign (``purpose="signing"``)."""
    from axes.helpers import get_username_from_data

    if credentials:
        username = get_username_from_data(credentials)
    else:
        username = get_username_from_data(getattr(request, "data", request.POST))
    if username is not None and credentials and credentials.get("purpose") == "signing":
        return signing_name(str(username))
    return username


def directly(user, password: str) -> bool:
    return user.check_password(password)


def as_login(request) -> PasswordCheck:
    """The check of a password typed in ``request``: True when it is right; LockedOut when this session's
    failures from its address have locked it (right or wrong)."""
    def check(user, password: str) -> bool:
        signed = authenticate(request=request, username=user.get_username(), password=password,
                              purpose="signing") is not None
        if getattr(request, "axes_locked_out", False):
            raise LockedOut
        if signed:  # a right password ends the count of wrong ones, as a login does
            from axes.utils import reset

            reset(ip=getattr(request, "axes_ip_address", None), username=signing_name(user.get_username()))
        return signed
    return check
