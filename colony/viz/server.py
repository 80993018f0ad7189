"""``colony viz``: serve the interactive page (`colony.viz.app`) on localhost.

The scenario is validated first, as ``colony run`` does (a bad one exits with status 2, one line
per problem naming the field, and starts nothing). The page is then served by Solara's own
server, ``solara run colony.viz.app --production``, in a child process told the scenario through
``COLONY_SCENARIO``; its address is printed on standard output, alone on its line, once the page
answers and its scripts and styles load. Ctrl-C (or SIGTERM) stops the child and the command.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import FrameType

from colony.scenario import ScenarioError, check_scenario, load_scenario

__all__ = [
    "DEFAULT_SCENARIO",
    "DESCRIPTION",
    "SCENARIO_ENV",
    "add_arguments",
    "serve_command",
    "stack_problems",
]

SCENARIO_ENV = "COLONY_SCENARIO"
DEFAULT_SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "quickstart.toml"

DESCRIPTION = (
    "Start the interactive page of a scenario (Mesa's Step, Play and Reset; the controls; the "
    "map, where a click on a forager shows its memory; foragers by state, food and coverage "
    "over time) on localhost, and print its "
    "address once it is up. Ctrl-C stops it. The scenario is checked first: a bad one exits "
    "with status 2, one line per problem naming the field."
)

STARTUP_TIMEOUT_S = 90.0  # the child imports solara, mesa and colony, then builds the app
STOP_TIMEOUT_S = 10.0
EXIT_FAILED = 1

# The page's scripts and styles, as the page's HTML names them: Solara serves them from its
# cache of CDN files (filled by the solara-assets package), else fetches them from the CDN.
_CDN_URL = re.compile(r"""(?:src|href)=["'](/_solara/cdn/[^"']+)["']""")


class _Stop(Exception):
    """SIGTERM, raised in the main thread so that the child is stopped on the way out."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``colony viz`` arguments to `parser`."""
    parser.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help="scenario TOML file (default: scenarios/quickstart.toml of this repository)",
    )
    parser.add_argument(
        "--port", type=int, default=0, help="port to listen on (default 0: a free one)"
    )
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)"
    )


def stack_problems() -> list[str]:
    """What in the installed packages keeps the page from working (empty when all is well).

    Mesa 3's SolaraViz is written for Vuetify 2: under ipyvuetify 3 (Vuetify 3) its component
    view fails (``solara.v.TabsItems`` is gone) and the page stays empty.
    """
    problems = []
    for name in ("ipyvuetify", "ipyvue"):
        try:
            got = version(name)
        except PackageNotFoundError:
            problems.append(f"{name} is not installed")
            continue
        if int(got.split(".")[0]) >= 2:
            problems.append(
                f"{name} {got} is installed; Mesa's SolaraViz needs {name}<2 (Vuetify 2): "
                f"pip install '{name}<2'"
            )
    return problems


def _free_port(host: str) -> int:
    with socket.socket(_family(host), socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _family(host: str) -> socket.AddressFamily:
    return socket.AF_INET6 if ":" in host else socket.AF_INET


def _check_address(host: str, port: int) -> list[str]:
    if not 0 <= port <= 65535:
        return [f"--port: must be between 0 and 65535 (got {port})"]
    try:
        socket.getaddrinfo(host, None)
    except (socket.gaierror, UnicodeError):
        return [f"--host: not an address of this machine (got {host!r})"]
    if port:
        try:
            with socket.socket(_family(host), socket.SOCK_STREAM) as s:
                s.bind((host, port))
        except OSError as exc:
            return [f"--port: cannot listen on {host}:{port} ({exc.strerror or exc})"]
    return []


def _url(host: str, port: int) -> str:
    return f"http://[{host}]:{port}/" if ":" in host else f"http://{host}:{port}/"


def _get(url: str, timeout: float) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=timeout) as response:
            return int(response.status), response.read()
    except urllib.error.HTTPError as exc:
        return int(exc.code), b""


def _wait_ready(child: subprocess.Popen, url: str, deadline: float) -> list[str]:
    """Wait until the page answers and its assets load; the problems if it never does."""
    while True:
        if child.poll() is not None:
            return [f"the page server stopped (status {child.returncode}) before it was ready"]
        if time.monotonic() > deadline:
            return [f"the page server did not answer at {url} in {STARTUP_TIMEOUT_S:.0f} s"]
        try:
            status, body = _get(url, timeout=5.0)
        except (OSError, urllib.error.URLError):
            time.sleep(0.2)
            continue
        if status != 200:
            return [f"the page server answered {status} at {url}"]
        break
    missing = []
    for path in sorted(set(_CDN_URL.findall(body.decode("utf-8", "replace")))):
        try:
            status, _ = _get(url.rstrip("/") + path, timeout=30.0)
        except (OSError, urllib.error.URLError):
            status = 0
        if status != 200:
            missing.append(path)
    if missing:
        return [
            f"the page's scripts and styles are not installed and cannot be fetched: "
            f"{', '.join(missing)}; install them with: pip install solara-assets"
        ]
    return []


def _stop(child: subprocess.Popen) -> None:
    """Stop the page server: SIGINT (what Ctrl-C sends), then SIGTERM, then SIGKILL."""
    for sig, wait in ((signal.SIGINT, STOP_TIMEOUT_S), (signal.SIGTERM, 5.0), (None, 5.0)):
        if child.poll() is not None:
            return
        with contextlib.suppress(ProcessLookupError):
            child.kill() if sig is None else child.send_signal(sig)
        with contextlib.suppress(subprocess.TimeoutExpired):
            child.wait(timeout=wait)


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise _Stop


def serve_command(args: argparse.Namespace) -> int:
    """Run ``colony viz``; returns the exit status.

    Raises:
        ScenarioError: for a bad scenario or a bad ``--port``/``--host`` (the CLI prints one
            line per problem and exits with status 2).
    """
    path = Path(args.scenario) if args.scenario is not None else DEFAULT_SCENARIO
    scenario = load_scenario(path)
    problems = check_scenario(scenario)
    if problems:
        raise ScenarioError(problems)
    problems = _check_address(args.host, args.port)
    if problems:
        raise ScenarioError(problems)
    problems = stack_problems()
    if problems:
        for line in problems:
            print(f"error: {line}", file=sys.stderr)
        return EXIT_FAILED

    host = args.host
    port = args.port or _free_port(host)
    url = _url(host, port)
    env = {
        **os.environ,
        SCENARIO_ENV: str(path.resolve()),
        # Solara reports every start to its makers unless told not to; this page stays local.
        "SOLARA_TELEMETRY_MIXPANEL_ENABLE": "False",
        # Solara's note on cookies behind an HTTPS proxy, at every page load: this page has none.
        "PYTHONWARNINGS": ",".join(
            w
            for w in (
                os.environ.get("PYTHONWARNINGS", ""),
                "ignore:Cookies with samesite=none:UserWarning",
            )
            if w
        ),
    }
    command = [
        sys.executable,
        "-m",
        "solara",
        "run",
        "colony.viz.app",
        "--host",
        host,
        "--port",
        str(port),
        "--production",
        "--no-open",
        "--no-check-version",
    ]
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    # The child's own messages go to our standard error (file descriptor 2): standard output
    # carries the address, alone.
    child = subprocess.Popen(command, env=env, stdin=subprocess.DEVNULL, stdout=2)
    try:
        problems = _wait_ready(child, url, time.monotonic() + STARTUP_TIMEOUT_S)
        if problems:
            for line in problems:
                print(f"error: {line}", file=sys.stderr)
            return EXIT_FAILED
        print(f"colony viz: {scenario.name} is served; Ctrl-C stops it", file=sys.stderr)
        print(url, flush=True)
        status = child.wait()
        if status == 0:  # stopped from outside (a Ctrl-C that reached it alone, say)
            print("colony viz: the page server has stopped", file=sys.stderr)
            return 0
        print(f"error: the page server stopped (status {status})", file=sys.stderr)
        return EXIT_FAILED
    except (KeyboardInterrupt, _Stop):
        print("colony viz: stopping", file=sys.stderr)
        return 0
    finally:
        _stop(child)
        signal.signal(signal.SIGTERM, previous)
