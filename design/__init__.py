"""Frequency-domain identification and robust control maths (numpy, scipy, python-control; never pydrake)."""
