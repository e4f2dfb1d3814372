"""The certified figures as every page states them (calibration/presentation.py)."""

from django import template

from calibration import presentation

register = template.Library()


@register.filter
def headline(certified):
    return presentation.headline(certified)


@register.filter
def figure(figures, key):
    """The figure of ``key`` among ``figures`` (presentation.headline), or None."""
    return next((f for f in figures or () if f.key == key), None)
