"""The uncertainty budget: one line per source and what it adds to the certified figures."""

from dataclasses import dataclass


@dataclass(frozen=True)
class BudgetLine:
    """One source of uncertainty: its own standard uncertainty, how it acts (its correlation
    structure), its degrees of freedom (None: infinite), and what it adds (k = 1, mm) to the CFL,
    to the distortion at the largest angle and to the point of symmetry (root sum of squares of x and y)."""

    source: str
    standard_uncertainty: float
    unit: str
    cfl_mm: float
    distortion_max_angle_mm: float
    point_of_symmetry_mm: float | None
    structure: str = ""
    dof: float | None = None

    def to_dict(self) -> dict:
        return {"source": self.source, "standard_uncertainty": self.standard_uncertainty, "unit": self.unit,
                "structure": self.structure, "dof": self.dof,
                "cfl_mm": self.cfl_mm, "distortion_max_angle_mm": self.distortion_max_angle_mm,
                "point_of_symmetry_mm": self.point_of_symmetry_mm}
