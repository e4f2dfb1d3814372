from django.conf import settings
from django.utils.functional import SimpleLazyObject

from accounts.abilities import roles_context
from accounts.permissions import is_lab_staff


def laboratory(request):
    return {
        "lab_name": settings.LAB_NAME,
        "is_lab_staff": SimpleLazyObject(lambda: is_lab_staff(request.user)),
        # what the user's roles allow: ``{% if may.audit %}`` (accounts/abilities.py)
        "may": SimpleLazyObject(lambda: roles_context(request.user)),
    }
