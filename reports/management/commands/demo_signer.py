"""``manage.py demo_signer FOLDER``: a demo CA and a signer named after the laboratory, and a demo timestamp
authority, for ``make run``.

Writes ``signer.key``, ``signer.pem`` and ``chain.pem``, the CA's ``root.key`` and its CRL ``root.crl``, and
``tsa.key``, ``tsa.pem`` and ``tsa-root.pem``, into FOLDER unless they are there already (each set on its own:
a signer made before the TSA keeps its root), and prints the settings that name them. A kept CA issues a new
CRL each time, so that the demo's stays current. Refuses to make one for a laboratory that is not a demo
(LAB_DEMO=0): a real laboratory installs the key and certificate of its CA (README, Signing key).
"""

from pathlib import Path

from django.conf import settings
from django.core.management.base import BaseCommand, CommandError

from reports.demo_keys import FILES, TSA_FILES, environment, make_demo_signer, make_demo_tsa, write_demo_crl


class Command(BaseCommand):
    help = "Make a demo signing CA and signer (DEMO in their names) for a demo laboratory."

    def add_arguments(self, parser):
        parser.add_argument("folder", type=Path)

    def handle(self, *args, folder, **options):
        if not settings.LAB_DEMO:
            raise CommandError("this laboratory is not a demo (LAB_DEMO=0): install its own signing key "
                               "(README, Signing key)")
        paths = {}
        for files, make, what in ((FILES, make_demo_signer, "CA and signer"),
                                  (TSA_FILES, make_demo_tsa, "timestamp authority")):
            found = {role: folder / name for role, name in files.items()}
            if all(path.exists() for path in found.values()):
                self.stdout.write(f"The demo {what} in {folder} is kept.")
                if files is FILES:
                    write_demo_crl(folder)
            else:
                found = make(folder, settings.LAB_NAME)
                self.stdout.write(f"Made a demo {what} for {settings.LAB_NAME} in {folder}.")
            paths.update(found)
        for name, value in environment(paths).items():
            self.stdout.write(f"{name}={value}")
