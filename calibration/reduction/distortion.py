"""Distortion of the images (eq 22), METHOD.md step 2."""


def distortion_mm(r_mm, efl_mm, tan_beta):
    """Radial distortion of each image, positive outward (eq 22): ``r - EFL tan beta``.

    Works elementwise on floats or arrays (r and tan beta of the same shape,
    EFL broadcast over the angles)."""
    return r_mm - efl_mm * tan_beta
