"""``colony viz``: start the SolaraViz page on localhost."""

from __future__ import annotations

import argparse

__all__ = ["DESCRIPTION", "add_arguments", "serve_command"]

DESCRIPTION = "Start the interactive page on localhost (not built yet)."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``colony viz`` arguments to `parser`."""
    parser.add_argument("scenario", nargs="?", default=None, help="scenario TOML file")


def serve_command(args: argparse.Namespace) -> int:
    """Run ``colony viz``; returns the exit status."""
    raise NotImplementedError("colony viz is issue 7")
