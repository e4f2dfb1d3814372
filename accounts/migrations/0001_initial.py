"""The staff's records move here from the records app (issue #32) as they are: the models enter this app's
state and keep their tables (``calibration_authorisation``, ...); nothing is copied, created or dropped."""

import django.db.models.deletion
import simple_history.models
from django.conf import settings
from django.db import migrations, models


class Migration(migrations.Migration):

    initial = True

    dependencies = [
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
        ('calibration', '0033_camera_platen_evidence'),
    ]

    operations = [
        migrations.SeparateDatabaseAndState(state_operations=[
            migrations.CreateModel(
                name='RateWindow',
                fields=[
                    ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                    ('key', models.CharField(max_length=200, unique=True)),
                    ('count', models.PositiveIntegerField(default=0)),
                    ('expires_at', models.DateTimeField(db_index=True)),
                ],
                options={
                    'db_table': 'calibration_ratewindow',
                },
            ),
            migrations.CreateModel(
                name='ApiToken',
                fields=[
                    ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                    ('digest', models.CharField(help_text="HMAC-SHA256 of the key under the server's secret", max_length=64, unique=True)),
                    ('prefix', models.CharField(help_text="The key's first characters, to tell tokens apart", max_length=8)),
                    ('created_at', models.DateTimeField(auto_now_add=True)),
                    ('user', models.ForeignKey(on_delete=django.db.models.deletion.CASCADE, related_name='api_tokens', to=settings.AUTH_USER_MODEL)),
                ],
                options={
                    'db_table': 'calibration_apitoken',
                    'ordering': ['user', '-created_at'],
                },
            ),
            migrations.CreateModel(
                name='HistoricalAuthorisation',
                fields=[
                    ('id', models.BigIntegerField(auto_created=True, blank=True, db_index=True, verbose_name='ID')),
                    ('work', models.CharField(choices=[('reduce', 'Measure, reduce and submit'), ('review', 'Review'), ('sign', 'Sign certificates'), ('administer', 'Administer accounts and equipment'), ('audit', 'Audit: read everything, the audit log included')], max_length=20)),
                    ('valid_from', models.DateField()),
                    ('valid_until', models.DateField(blank=True, help_text='The last day; empty: until revoked', null=True)),
                    ('granted_at', models.DateTimeField(blank=True, editable=False)),
                    ('revoked_on', models.DateField(blank=True, help_text='The first day it no longer holds', null=True)),
                    ('awaiting_confirmation', models.BooleanField(default=False, help_text='Granted, not yet confirmed: not in force')),
                    ('confirmed_at', models.DateTimeField(blank=True, null=True)),
                    ('history_id', models.AutoField(primary_key=True, serialize=False)),
                    ('history_date', models.DateTimeField(db_index=True)),
                    ('history_change_reason', models.CharField(max_length=100, null=True)),
                    ('history_type', models.CharField(choices=[('+', 'Created'), ('~', 'Changed'), ('-', 'Deleted')], max_length=1)),
                    ('confirmed_by', models.ForeignKey(blank=True, db_constraint=False, help_text="The second administrator (or the site's superuser)", null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('granted_by', models.ForeignKey(blank=True, db_constraint=False, help_text='Empty: recorded from a role held before authorisations were kept', null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('history_user', models.ForeignKey(null=True, on_delete=django.db.models.deletion.SET_NULL, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('revoked_by', models.ForeignKey(blank=True, db_constraint=False, null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('user', models.ForeignKey(blank=True, db_constraint=False, null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to=settings.AUTH_USER_MODEL)),
                ],
                options={
                    'verbose_name': 'historical authorisation',
                    'verbose_name_plural': 'historical authorisations',
                    'db_table': 'calibration_historicalauthorisation',
                    'ordering': ('-history_date', '-history_id'),
                    'get_latest_by': ('history_date', 'history_id'),
                },
                bases=(simple_history.models.HistoricalChanges, models.Model),
            ),
            migrations.CreateModel(
                name='HistoricalStaffProfile',
                fields=[
                    ('id', models.BigIntegerField(auto_created=True, blank=True, db_index=True, verbose_name='ID')),
                    ('title', models.CharField(blank=True, help_text='e.g. Head of the calibration laboratory', max_length=100)),
                    ('history_id', models.AutoField(primary_key=True, serialize=False)),
                    ('history_date', models.DateTimeField(db_index=True)),
                    ('history_change_reason', models.CharField(max_length=100, null=True)),
                    ('history_type', models.CharField(choices=[('+', 'Created'), ('~', 'Changed'), ('-', 'Deleted')], max_length=1)),
                    ('history_user', models.ForeignKey(null=True, on_delete=django.db.models.deletion.SET_NULL, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('invited_by', models.ForeignKey(blank=True, db_constraint=False, help_text='Who opened the account; empty: the command line', null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('user', models.ForeignKey(blank=True, db_constraint=False, null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to=settings.AUTH_USER_MODEL)),
                ],
                options={
                    'verbose_name': 'historical staff profile',
                    'verbose_name_plural': 'historical staff profiles',
                    'db_table': 'calibration_historicalstaffprofile',
                    'ordering': ('-history_date', '-history_id'),
                    'get_latest_by': ('history_date', 'history_id'),
                },
                bases=(simple_history.models.HistoricalChanges, models.Model),
            ),
            migrations.CreateModel(
                name='StaffProfile',
                fields=[
                    ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                    ('title', models.CharField(blank=True, help_text='e.g. Head of the calibration laboratory', max_length=100)),
                    ('invited_by', models.ForeignKey(blank=True, help_text='Who opened the account; empty: the command line', null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('user', models.OneToOneField(on_delete=django.db.models.deletion.PROTECT, related_name='staff_profile', to=settings.AUTH_USER_MODEL)),
                ],
                options={
                    'db_table': 'calibration_staffprofile',
                },
            ),
            migrations.CreateModel(
                name='Authorisation',
                fields=[
                    ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                    ('work', models.CharField(choices=[('reduce', 'Measure, reduce and submit'), ('review', 'Review'), ('sign', 'Sign certificates'), ('administer', 'Administer accounts and equipment'), ('audit', 'Audit: read everything, the audit log included')], max_length=20)),
                    ('valid_from', models.DateField()),
                    ('valid_until', models.DateField(blank=True, help_text='The last day; empty: until revoked', null=True)),
                    ('granted_at', models.DateTimeField(auto_now_add=True)),
                    ('revoked_on', models.DateField(blank=True, help_text='The first day it no longer holds', null=True)),
                    ('awaiting_confirmation', models.BooleanField(default=False, help_text='Granted, not yet confirmed: not in force')),
                    ('confirmed_at', models.DateTimeField(blank=True, null=True)),
                    ('confirmed_by', models.ForeignKey(blank=True, help_text="The second administrator (or the site's superuser)", null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('granted_by', models.ForeignKey(blank=True, help_text='Empty: recorded from a role held before authorisations were kept', null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('revoked_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                    ('user', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='authorisations', to=settings.AUTH_USER_MODEL)),
                ],
                options={
                    'db_table': 'calibration_authorisation',
                    'ordering': ['user', 'work', '-valid_from', '-id'],
                    'constraints': [models.CheckConstraint(condition=models.Q(('valid_until__isnull', True), ('valid_until__gte', models.F('valid_from')), _connector='OR'), name='authorisation_until_after_from'), models.CheckConstraint(condition=models.Q(('granted_by', models.F('user')), _negated=True), name='authorisation_not_self_granted'), models.CheckConstraint(condition=models.Q(models.Q(('confirmed_by', models.F('user')), _negated=True), models.Q(('confirmed_by', models.F('granted_by')), _negated=True)), name='authorisation_confirmed_by_a_third')],
                },
            ),
        ]),
    ]
