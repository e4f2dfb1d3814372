"""Sortable headers and page links that keep the rest of the query string."""

from django import template
from django.utils.html import format_html

register = template.Library()


def _query(request, **changes) -> str:
    query = request.GET.copy()
    for key, value in changes.items():
        if value is None:
            query.pop(key, None)
        else:
            query[key] = value
    return query.urlencode()


@register.simple_tag(takes_context=True)
def sort_header(context, label: str, key: str, numeric: bool = False):
    request = context["request"]
    current = request.GET.get("sort", "")
    descending = current == key
    arrow = " \u25b2" if current == key else " \u25bc" if current == f"-{key}" else ""
    url = "?" + _query(request, sort=f"-{key}" if descending else key, page=None)
    if numeric:
        return format_html('<th class="num"><a href="{}">{}{}</a></th>', url, label, arrow)
    return format_html('<th><a href="{}">{}{}</a></th>', url, label, arrow)


@register.simple_tag(takes_context=True)
def page_url(context, number) -> str:
    return "?" + _query(context["request"], page=number)
