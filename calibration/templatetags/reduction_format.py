"""How the pages show the figures of a reduction: the filters of common/numbers.py, and two of the templates' own."""

from django import template

from common import numbers

register = template.Library()

# The numbers as filters, by their names in common/numbers.py.
FILTERS = (
    "mm", "mm4", "deg", "beta", "minutes", "um", "times", "expanded", "basis", "notation", "minus", "fixed1",
    "fixed2", "fixed3", "sci", "along_diagonals", "semi_diagonal", "measured_by", "departure_arcsec", "unit",
    "rss_xy",
)
for _name in FILTERS:
    register.filter(_name, getattr(numbers, _name))


@register.simple_tag
def once_field():
    """The hidden one-time token of a slow action's form (common/once.py)."""
    from django.utils.html import format_html

    from common import once

    return format_html('<input type="hidden" name="{}" value="{}">', once.FIELD, once.new_token())


@register.filter
def get(mapping, key):
    """``mapping[key]`` in a template (a key that is a variable); a list takes an index."""
    if isinstance(mapping, (list, tuple)):
        return mapping[key] if isinstance(key, int) and -len(mapping) <= key < len(mapping) else None
    return mapping.get(key) if hasattr(mapping, "get") else None
