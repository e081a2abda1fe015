"""Timing: every motion time-parameterised; both robots on one clock."""
