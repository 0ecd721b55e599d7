"""Section III: excitation, FRF, grey-box fit, the identified model and W_Delta."""
