"""The table of the database cache (settings.CACHES), so that ``migrate`` is the whole set-up."""

from django.core.management import call_command
from django.db import migrations


def create_cache_table(apps, schema_editor):
    call_command("createcachetable", database=schema_editor.connection.alias, verbosity=0)


def drop_cache_table(apps, schema_editor):
    schema_editor.execute(f"DROP TABLE IF EXISTS {schema_editor.quote_name('calibration_cache')}")


class Migration(migrations.Migration):

    dependencies = [
        ('calibration', '0008_files_in_storage'),
    ]

    operations = [
        migrations.RunPython(create_cache_table, drop_cache_table, elidable=False),
    ]
