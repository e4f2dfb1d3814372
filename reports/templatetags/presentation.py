"""The certified figures as every page states them (reports/presentation.py)."""

from django import template
from django.utils.safestring import mark_safe

from calibration import plots
from reports import presentation

register = template.Library()


@register.filter
def semi_diagonal_plot(entries):
    """The distortion along each semi-diagonal as a figure (inline SVG, drawn once and cached)."""
    return mark_safe(plots.semi_diagonal_figure(entries)) if entries else ""  # noqa: S308 - our own SVG


@register.filter
def headline(certified):
    return presentation.headline(certified)


@register.filter
def figure(figures, key):
    """The figure of ``key`` among ``figures`` (presentation.headline), or None."""
    return next((f for f in figures or () if f.key == key), None)


@register.filter
def sentence(text):
    """A reason or a fix as one sentence: a capital first and one full stop at the end (a text that already
    ends with one gets no second)."""
    text = str(text).strip()
    if not text:
        return ""
    text = text[0].upper() + text[1:]
    return text if text[-1] in ".!?" else text + "."
