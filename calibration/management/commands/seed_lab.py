"""``manage.py seed_lab``: a large synthetic laboratory for benchmarks.

    python manage.py seed_lab --cameras 10000 --plates 100000

Customers own ten cameras each; every calibration has two plates (1A and
2B). Plates are created without r-tables: the benchmarks upload them. Adds
to what is there; meant for a scratch database, never a production one.
"""

import datetime
from pathlib import Path

from django.core.management.base import BaseCommand
from django.db import transaction

from calibration import services
from calibration.models import Calibration, Camera, Customer, Plate
from equipment.models import Calibrator

BATCH = 5000
SEED = Path(__file__).resolve().parents[2] / "demo" / "seed-plate-1A"


class Command(BaseCommand):
    help = "Seed many customers, cameras, calibrations and plates (for benchmarks)."

    def add_arguments(self, parser):
        parser.add_argument("--cameras", type=int, default=10_000)
        parser.add_argument("--plates", type=int, default=100_000)

    def handle(self, *args, cameras, plates, **options):
        with transaction.atomic():
            calibrator = Calibrator.objects.create(name="Seeded calibrator",
                                                   serial=f"SEED-{Calibrator.objects.count() + 1}")
            configuration = services.calibrator_configuration_create(
                calibrator=calibrator,
                file=services.UploadedFile("calibrator.csv", (SEED / "calibrator.csv").read_bytes()),
            )
        start = Customer.objects.count()
        customers = Customer.objects.bulk_create(
            (Customer(name=f"Seeded customer {start + i:06d}", contact=f"contact{i}@example.org")
             for i in range((cameras + 9) // 10)), batch_size=BATCH)
        made = Camera.objects.bulk_create(
            (Camera(customer=customers[i // 10], make=("Wild", "Zeiss", "Leica")[i % 3], model=f"RC{10 + i % 20}",
                    serial=f"SC{start * 10 + i:07d}", nominal_focal_length_mm=("152.400", "88.000", "305.000")[i % 3])
             for i in range(cameras)), batch_size=BATCH)
        self.stdout.write(f"{len(customers)} customers, {len(made)} cameras")
        day = datetime.date(2020, 1, 1)
        calibrations = Calibration.objects.bulk_create(
            (Calibration(camera=made[i % len(made)], configuration=configuration,
                         calibrated_on=day + datetime.timedelta(days=i % 2000),
                         status=(Calibration.Status.ISSUED if i % 10 else Calibration.Status.IN_PROGRESS))
             for i in range(plates // 2)), batch_size=BATCH)
        Plate.objects.bulk_create(
            (Plate(calibration=c, label=label, orientation_deg=orientation)
             for c in calibrations for label, orientation in (("1A", 0.0), ("2B", 180.0))), batch_size=BATCH)
        self.stdout.write(self.style.SUCCESS(f"{len(calibrations)} calibrations, {2 * len(calibrations)} plates"))
