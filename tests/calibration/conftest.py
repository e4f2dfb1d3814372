import shutil
import subprocess
import sys

import pytest

from tests.servers import ROOT, production_environment


@pytest.fixture(scope="session")
def production_site(tmp_path_factory):
    """A site as ``make serve`` prepares it (migrated, static files collected, the demo lab loaded),
    made once for the server tests: each test serves a copy of its database and files."""
    site = tmp_path_factory.mktemp("site")
    env = production_environment(site)
    # migrate, collectstatic and load_demo, as `make serve` and `make run` call them, in one process
    prepare = ("import django; django.setup(); from django.core.management import call_command; "
               "call_command('migrate', verbosity=0); call_command('collectstatic', interactive=False, verbosity=0); "
               "call_command('load_demo')")
    done = subprocess.run([sys.executable, "-c", prepare], cwd=ROOT, env=env, timeout=300, capture_output=True,
                          text=True)
    assert done.returncode == 0, f"preparing the site failed ({done.returncode}):\n{done.stderr[-3000:]}"
    return site, env


@pytest.fixture
def served_copy(production_site, tmp_path):
    """The environment of a server on a copy of the prepared site (its own database and stored files)."""
    site, env = production_site
    shutil.copy(site / "serve.sqlite3", tmp_path / "serve.sqlite3")
    shutil.copytree(site / "media", tmp_path / "media")
    return {**env, "DATABASE_URL": f"sqlite:///{tmp_path / 'serve.sqlite3'}", "MEDIA_ROOT": str(tmp_path / "media")}


@pytest.fixture
def served_from_bucket(production_site, tmp_path, s3_server):
    """The environment of a server on a copy of the prepared site whose files are in a bucket of its own
    (``STORAGE=s3`` on the tests' S3 server): the site's files copied into it as an operator moving to object
    storage would, with boto3; its MEDIA_ROOT a folder that must stay absent. The bucket, for the test."""
    site, env = production_site
    shutil.copy(site / "serve.sqlite3", tmp_path / "serve.sqlite3")
    bucket = s3_server.new_bucket()
    for path in sorted((site / "media").rglob("*")):
        if path.is_file():
            bucket.put(f"files/{path.relative_to(site / 'media').as_posix()}", path.read_bytes())
    served = {**env, "DATABASE_URL": f"sqlite:///{tmp_path / 'serve.sqlite3'}", "MEDIA_ROOT": str(tmp_path / "unused"),
              "BACKUP_DIR": str(tmp_path / "unused-backups"), **s3_server.environment(bucket.name)}
    return served, bucket
