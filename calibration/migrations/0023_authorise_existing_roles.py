"""Authorisations for the people who held a role before authorisations were kept: the role's work, from the
day the account joined, granted by nobody recorded (granted_by empty says so on the staff page)."""

from django.db import migrations

ROLE_WORK = {"Technician": "reduce", "Reviewer": "review", "Signatory": "sign"}


def forward(apps, schema_editor):
    User = apps.get_model("auth", "User")
    Authorisation = apps.get_model("calibration", "Authorisation")
    for user in User.objects.filter(groups__name__in=ROLE_WORK).distinct():
        for role in user.groups.filter(name__in=ROLE_WORK).values_list("name", flat=True):
            Authorisation.objects.get_or_create(user=user, work=ROLE_WORK[role],
                                                defaults={"valid_from": user.date_joined.date()})


class Migration(migrations.Migration):
    dependencies = [("calibration", "0022_authorisations")]
    operations = [migrations.RunPython(forward, migrations.RunPython.noop)]
