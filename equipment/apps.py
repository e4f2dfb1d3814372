from django.apps import AppConfig


class EquipmentConfig(AppConfig):
    """The laboratory's equipment: calibrators and their configurations, comparators, thermometers."""

    name = "equipment"
    verbose_name = "Equipment"
