"""The stated inputs of the adjustment, declared once: each standard uncertainty (and the expansion) with its
unit, default, bounds, how a certificate names it, where a laboratory states it and its setting.

Everything else is made from ``INPUTS``: the keywords' check (``options.Options``), the calibrator
configuration's fields (equipment/models.py), the configuration form, the laboratory's settings and their
defaults (config/settings/base.py), the flags of ``manage.py certify``, the certificate's list of inputs and
the calibrator's page (reports/certification.py). The seal of a configuration holds every field it has, so a
new one is sealed with it. Adding an input is one ``Input`` here, its use in the model's equations, and the
migration of the configuration's new field; ``tests/reduction/test_stated_inputs.py`` fails when a part is
missing.
"""

from dataclasses import dataclass

# Where a laboratory states an input: the calibrator configuration (else the laboratory's setting), the camera
# (its recorded platen), or only the laboratory's setting.
CONFIGURATION, CAMERA, LABORATORY = "configuration", "camera", "laboratory"


@dataclass(frozen=True)
class Input:
    name: str  # the adjustment's keyword, the configuration's field, the command's --flag
    label: str  # how the certificate names it: "u(r)"
    unit: str  # "mm", "°", "ppm", "°C", "ppm/K"
    default: float  # the adjustment's default and the laboratory setting's
    minimum: float
    maximum: float  # beyond it the adjustment is no longer linear, or the value is a typing error
    meaning: str  # what it is, as the configuration's field and its form say
    stated_by: str = CONFIGURATION
    comparator_field: str = ""  # the field of a comparator's certificate that states it, if one does

    @property
    def setting(self) -> str:
        """The laboratory's setting: ``LAB_`` and the name in capitals (LAB_U_R_MM)."""
        return f"LAB_{self.name.upper()}"

    @property
    def flag(self) -> str:
        """The flag of ``manage.py certify``: --u-r-mm."""
        return "--" + self.name.replace("_", "-")


INPUTS = (
    Input("u_r_mm", "u(r)", "mm", 0.002, 1e-6, 1.0, "Standard uncertainty of one measured r (mm)",
          comparator_field="repeatability_mm"),
    Input("u_beta_deg", "u(β)", "°", 1.0 / 3600, 0.0, 1.0,
          "Standard uncertainty of each calibrated collimator angle (degrees)"),
    Input("u_center_mm", "u(central image)", "mm", 0.001, 0.0, 1.0,
          "Standard uncertainty of pointing the central image (mm)"),
    Input("scale_ppm", "u(scale)", "ppm", 0.0, 0.0, 1e4, "Standard uncertainty of the comparator's scale (ppm)",
          comparator_field="scale_ppm"),
    Input("flatness_mm", "u(flatness)", "mm", 0.0, 0.0, 1.0,
          "Standard uncertainty of each plate's emulsion dome (mm)", comparator_field="flatness_mm"),
    Input("platen_flatness_mm", "u(platen flatness, common to every plate)", "mm", 0.0, 0.0, 1.0,
          "Standard uncertainty of one dome common to every plate: the camera's platen (mm)", stated_by=CAMERA),
    Input("u_tip_repeat_deg", "u(tip repeatability)", "°", 0.0, 0.0, 1.0,
          "Standard uncertainty, per component, of each plate's own set-up tip about the common one (degrees)"),
    Input("u_temperature_c", "u(temperature)", "°C", 0.0, 0.0, 100.0,
          "Standard uncertainty of the plates' temperature on the comparator (°C)"),
    Input("expansion_ppm_per_k", "expansion, plate less scale", "ppm/K", 0.0, -100.0, 100.0,
          "Expansion of the plate glass less that of the comparator's scale (ppm/K)"),
    Input("decentring_mm", "decentring bound", "mm", 0.0, 0.0, 1.0,
          "Stated bound on the lens's decentring profile at the largest angle (mm); not determined from radial "
          "r-tables"),
    Input("u_fiducial_mm", "u(fiducial mark pointing)", "mm", 0.001, 0.0, 1.0,
          "Standard uncertainty of pointing a fiducial mark on the comparator, per coordinate (mm)",
          stated_by=LABORATORY),
)
BY_NAME = {spec.name: spec for spec in INPUTS}


def stated_by(where: str) -> tuple[Input, ...]:
    return tuple(spec for spec in INPUTS if spec.stated_by == where)
