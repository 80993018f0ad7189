"""A ``colony`` command in a process of its own, forked from a server that imported colony once.

The kill harness (`test_killed_writes`) starts many real ``colony`` processes and kills them; a
fresh interpreter would spend most of each one importing. Each process here is a fork of a
multiprocessing fork server that has imported colony; it runs `colony.cli.main` as the
``colony`` command does and exits with its status.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from pathlib import Path

PRELOAD = [
    "tests.cli._forked",
    "colony.cli",
    "colony.sweep",
    "colony.outdir",
    "colony.community.model",
    "colony.viz.draw",
]


def context() -> multiprocessing.context.ForkServerContext:
    """The fork server's context (started with colony imported, if this process starts it)."""
    from multiprocessing import forkserver

    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD)
    forkserver.ensure_running()
    return ctx


def command(argv: list[str], cwd: str, env: dict[str, str], log: str, no_exchange: bool) -> None:
    """Run ``colony ARGV`` in `cwd` with `env` added; stdout and stderr go to `log`.

    `no_exchange`: as on a system without ``renameat2`` (the fallback of two renames).
    """
    os.chdir(cwd)
    os.environ.update(env)
    handle = Path(log).open("w")
    sys.stdout = sys.stderr = handle
    import colony.outdir
    from colony.cli import main

    if no_exchange:
        colony.outdir.exchange = lambda a, b: False
    status = main(argv)
    handle.flush()
    os._exit(status)
