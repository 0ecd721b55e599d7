"""Diagram builders and runners: the only package importing both ``systems`` and ``design``."""
