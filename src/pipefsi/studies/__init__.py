"""Parameter studies (issue 6)."""
