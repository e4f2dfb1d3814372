"""The resultant tipping of a plate (METHOD.md step 7)."""

import math


def resultant_displacement_mm(components) -> tuple[float, float]:
    """The displacement d of the central image from the point of symmetry.

    Parameters
    ----------
    components : iterable of (u_x, u_y, c_mm)
        For each diameter, the unit vector toward its second bank in the
        fiducial frame and the component c (f tan epsilon of the diameter)
        of d along it.

    Returns
    -------
    (x_mm, y_mm)
        d in the fiducial frame: the solution of ``d . u = c`` for every
        diameter (exact for two, least squares for more).
    """
    # Normal equations of the 2 x 2 system; for two diameters they have the
    # same solution as d . u = c itself.
    sxx = sxy = syy = bx = by = 0.0
    for ux, uy, c in components:
        sxx += ux * ux
        sxy += ux * uy
        syy += uy * uy
        bx += ux * c
        by += uy * c
    determinant = sxx * syy - sxy * sxy
    return (syy * bx - sxy * by) / determinant, (sxx * by - sxy * bx) / determinant


def unit_vector(azimuth_deg: float, orientation_deg: float) -> tuple[float, float]:
    """Direction of a bank in the fiducial frame: a bank at azimuth theta lies at
    theta - omega on a plate exposed at orientation omega."""
    angle = math.radians(azimuth_deg - orientation_deg)
    return math.cos(angle), math.sin(angle)
