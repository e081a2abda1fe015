"""Consumers of a Solution: the plan file (JSON)."""
