"""The ``pipefsi sweep``command (placeholder until implemented)."""

from __future__ import annotations


def add_parser(sub) -> None:
    """Register the subcommand (not yet available)."""
    sub.add_parser("sweep", help="(not yet implemented)")


def run(args) -> int:
    """Run the subcommand."""
    from ..errors import PipefsiError
    raise PipefsiError("pipefsi sweep is not implemented yet")
