"""Parameter sweeps: a grid of scenarios over seeds, on local processes or a Dask cluster."""

from __future__ import annotations

import argparse

__all__ = ["DESCRIPTION", "add_arguments", "sweep_command"]

DESCRIPTION = "Run every point of a sweep file's grid for every seed (not built yet)."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``colony sweep`` arguments to `parser`."""
    parser.add_argument("sweep", help="sweep TOML file")


def sweep_command(args: argparse.Namespace) -> int:
    """Run ``colony sweep``; returns the exit status."""
    raise NotImplementedError("colony sweep is issue 8")
