"""Verification and validation catalogue (issue 5)."""
