"""The closed loops of Section IV-B as Drake diagrams: the compensated arm (eq (4)), the preview
H-infinity and the inversion-based loops, their shared parts, the linear prediction of eq (29)."""
