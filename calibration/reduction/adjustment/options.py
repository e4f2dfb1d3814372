"""The choices and stated inputs of one adjustment: the method and the plausible size of each input."""

# The method an evaluation was made with, so that an issued certificate is reproduced by its own: "2.0" grew
# every adjusted input by the Birge ratio (the calibrated angles too), took a decentring bound as uniform on
# its disc and budgeted no spread between plates.
METHODS = ("2.0", "2.1")
METHOD = "2.1"
# The largest standard uncertainty of each input that this method can mean (beyond it the adjustment is no longer
# linear, or the input is a typing error): mm, degrees, ppm, degC.
PLAUSIBLE_MAX = {"u_r_mm": 1.0, "u_beta_deg": 1.0, "u_center_mm": 1.0, "scale_ppm": 1e4, "flatness_mm": 1.0,
                  "platen_flatness_mm": 1.0, "u_tip_repeat_deg": 1.0, "u_temperature_c": 100.0, "decentring_mm": 1.0,
                  "u_fiducial_mm": 1.0}
