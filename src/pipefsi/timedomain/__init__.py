"""Time-domain response (issue 8)."""
