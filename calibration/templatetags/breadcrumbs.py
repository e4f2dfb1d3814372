from django import template

from calibration.breadcrumbs import trail

register = template.Library()


@register.inclusion_tag("calibration/_breadcrumbs.html", takes_context=True)
def breadcrumbs(context, obj, last=None):
    """``{% breadcrumbs plate %}``: the trail to a record, led by the list the user came from."""
    return {"steps": trail(context["request"], obj, last)}
