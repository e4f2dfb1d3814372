"""Four eyes on grants: an authorisation holds once a second administrator confirms it, and the lab
administrator and auditor roles are themselves works (administer, audit) authorised and confirmed. The lab
administrators and auditors of today keep their roles: each gets its administer or audit authorisation, recorded from the role held (no grantor), in force
from today (audit/migrations/0007 seals them, with every authorisation and staff profile's new facts)."""

import django.db.models.deletion
from django.conf import settings
from django.db import migrations, models




def forward(apps, schema_editor):
    from django.utils import timezone

    Authorisation = apps.get_model("calibration", "Authorisation")
    User = apps.get_model("auth", "User")
    today = timezone.localdate()
    for role, work in (("Lab administrator", "administer"), ("Auditor", "audit")):
        for user in User.objects.filter(groups__name=role).distinct().order_by("pk"):
            if not Authorisation.objects.filter(user=user, work=work).exists():
                Authorisation.objects.create(user=user, work=work, valid_from=today)


class Migration(migrations.Migration):

    dependencies = [
        ('calibration', '0029_keyed_api_tokens'),
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
    ]

    operations = [
        migrations.AddField(
            model_name='authorisation',
            name='awaiting_confirmation',
            field=models.BooleanField(default=False, help_text='Granted, not yet confirmed: not in force'),
        ),
        migrations.AddField(
            model_name='authorisation',
            name='confirmed_at',
            field=models.DateTimeField(blank=True, null=True),
        ),
        migrations.AddField(
            model_name='authorisation',
            name='confirmed_by',
            field=models.ForeignKey(blank=True, help_text="The second administrator (or the site's superuser)", null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL),
        ),
        migrations.AddField(
            model_name='historicalauthorisation',
            name='awaiting_confirmation',
            field=models.BooleanField(default=False, help_text='Granted, not yet confirmed: not in force'),
        ),
        migrations.AddField(
            model_name='historicalauthorisation',
            name='confirmed_at',
            field=models.DateTimeField(blank=True, null=True),
        ),
        migrations.AddField(
            model_name='historicalauthorisation',
            name='confirmed_by',
            field=models.ForeignKey(blank=True, db_constraint=False, help_text="The second administrator (or the site's superuser)", null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to=settings.AUTH_USER_MODEL),
        ),
        migrations.AddField(
            model_name='historicalstaffprofile',
            name='invited_by',
            field=models.ForeignKey(blank=True, db_constraint=False, help_text='Who opened the account; empty: the command line', null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to=settings.AUTH_USER_MODEL),
        ),
        migrations.AddField(
            model_name='staffprofile',
            name='invited_by',
            field=models.ForeignKey(blank=True, help_text='Who opened the account; empty: the command line', null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL),
        ),
        migrations.AlterField(
            model_name='authorisation',
            name='work',
            field=models.CharField(choices=[('reduce', 'Measure, reduce and submit'), ('review', 'Review'), ('sign', 'Sign certificates'), ('administer', 'Administer accounts and equipment'), ('audit', 'Audit: read everything, the audit log included')], max_length=20),
        ),
        migrations.AlterField(
            model_name='historicalauthorisation',
            name='work',
            field=models.CharField(choices=[('reduce', 'Measure, reduce and submit'), ('review', 'Review'), ('sign', 'Sign certificates'), ('administer', 'Administer accounts and equipment'), ('audit', 'Audit: read everything, the audit log included')], max_length=20),
        ),
        migrations.AlterField(
            model_name='historicalstaffprofile',
            name='title',
            field=models.CharField(blank=True, help_text='e.g. Head of the calibration laboratory', max_length=100),
        ),
        migrations.AlterField(
            model_name='staffprofile',
            name='title',
            field=models.CharField(blank=True, help_text='e.g. Head of the calibration laboratory', max_length=100),
        ),
        migrations.AddConstraint(
            model_name='authorisation',
            constraint=models.CheckConstraint(condition=models.Q(models.Q(('confirmed_by', models.F('user')), _negated=True), models.Q(('confirmed_by', models.F('granted_by')), _negated=True)), name='authorisation_confirmed_by_a_third'),
        ),
        migrations.RunPython(forward, migrations.RunPython.noop),
    ]
