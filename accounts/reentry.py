"""A password typed again to sign: how it is checked is handed to the service that signs, which takes no request.

A page or the API hands ``as_login(request)``: the password is then a login like any other (django-axes counts
a wrong one and locks the session's address after repeated failures; a right one ends the count). Without a
request (``load_demo``, scripts) ``directly`` checks it against the account.
"""

from collections.abc import Callable

from django.contrib.auth import authenticate


class LockedOut(Exception):
    """Too many wrong passwords from this address: signing is locked for a while."""


PasswordCheck = Callable[[object, str], bool]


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

            reset(ip=getattr(request, "axes_ip_address", None), username=user.get_username())
        return signed
    return check
