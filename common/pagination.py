"""The API's pagination: ``?page=`` is a whole number from 1, as the schema says."""

from rest_framework.exceptions import NotFound
from rest_framework.pagination import PageNumberPagination


class StrictPageNumberPagination(PageNumberPagination):
    """Anything but a whole number from 1 is a 404 (DRF alone reads an empty page as the first)."""

    def paginate_queryset(self, queryset, request, view=None):
        page = request.query_params.get(self.page_query_param)
        if page is not None and not (page.isascii() and page.isdigit() and int(page) >= 1):
            raise NotFound("Invalid page: a whole number from 1.")
        return super().paginate_queryset(queryset, request, view)
