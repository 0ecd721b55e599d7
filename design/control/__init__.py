"""Section IV: the H-infinity feedback and preview feedforward, their tuning, reduction,
discretization, the preview law and the controller file."""
