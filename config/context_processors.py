"""What every staff page's navigation shows beside Dashboard: the items waiting for this user."""

from django.utils.functional import SimpleLazyObject

from accounts.permissions import is_lab_staff
from config.dashboard import waiting_count


def waiting(request):
    def count():  # the dashboard's own queues: one rule
        return waiting_count(request) if is_lab_staff(request.user) else 0

    return {"waiting": SimpleLazyObject(count)}
