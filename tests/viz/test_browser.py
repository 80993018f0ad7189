"""The interactive page in a real browser: ``colony viz`` served on loopback, driven with
Playwright in Debian's Chromium (never a downloaded browser build).

One test, in the order a person would go: the page loads at step 0; Step advances the counter;
the map shows the obstacles; Play runs and Pause stops it; picking a forager lays its memory over
the map; the server stops on SIGTERM to its process group. Every wait is bounded.
"""

from __future__ import annotations

import io
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import matplotlib.colors as mcolors
import numpy as np
import pytest
from PIL import Image

from colony.viz.draw import OBSTACLE_COLOR

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
START_TIMEOUT_S = 120.0  # the server imports solara, mesa and colony; CI machines are small
UI_TIMEOUT_MS = 30_000


def _free_loopback_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(1.0)
        return s.connect_ex(("127.0.0.1", port)) == 0


def _share_of(png: bytes, color: str, tol: int = 10) -> float:
    """Fraction of the image's pixels within `tol` (per channel, of 255) of `color`."""
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    target = np.array([round(255 * c) for c in mcolors.to_rgb(color)], dtype=np.int16)
    return float((np.abs(rgb - target).max(axis=-1) <= tol).mean())


def _changed_share(a: bytes, b: bytes) -> float:
    """Fraction of pixels that differ between two screenshots of one element."""
    x = np.asarray(Image.open(io.BytesIO(a)).convert("RGB"), dtype=np.int16)
    y = np.asarray(Image.open(io.BytesIO(b)).convert("RGB"), dtype=np.int16)
    if x.shape != y.shape:
        return 1.0
    return float((np.abs(x - y).max(axis=-1) > 24).mean())


def settled(read, *, quiet_ms: int = 1000, timeout_s: float = 20.0) -> int:
    """`read()` once it has kept its value for `quiet_ms`."""
    deadline = time.monotonic() + timeout_s
    value = read()
    while time.monotonic() < deadline:
        time.sleep(quiet_ms / 1000)
        again = read()
        if again == value:
            return value
        value = again
    pytest.fail(f"the step counter did not settle in {timeout_s:.0f} s")


class _Server:
    """``colony viz`` in its own process group, its address read from standard output."""

    def __init__(self, log: Path, port: int):
        self.log = log
        self.port = port
        self._log_file = log.open("w")
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "colony",
                "viz",
                "scenarios/quickstart.toml",
                "--port",
                f"{port}",
            ],
            cwd=REPO,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=self._log_file,
            text=True,
            start_new_session=True,  # its own process group, the solara child included
        )
        self._lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._lines.put(line.strip())

    def address(self, timeout: float) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self._lines.get(timeout=0.5)
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
                continue
            if line.startswith("http://"):
                return line
        status = self.proc.poll()
        why = f"exited with status {status}" if status is not None else f"took over {timeout:.0f} s"
        pytest.fail(f"colony viz printed no address: it {why}; its log:\n{self.text()}")

    def text(self) -> str:
        self._log_file.flush()
        return self.log.read_text()

    def stop(self) -> int | None:
        """SIGTERM to the whole group; SIGKILL if it lingers. The exit status, or None."""
        status = None
        for sig, wait in ((signal.SIGTERM, 30.0), (signal.SIGKILL, 10.0)):
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                status = self.proc.wait(timeout=wait)
                break
            except subprocess.TimeoutExpired:
                continue
        self._log_file.close()
        return status if sig == signal.SIGTERM else None


def test_page_steps_plays_and_shows_a_foragers_memory(tmp_path):
    if not Path(CHROMIUM).exists():
        pytest.fail(
            f"{CHROMIUM} is missing: the browser test drives Debian's Chromium "
            "(`make test` installs it: apt-get install chromium)"
        )
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import expect, sync_playwright

    def shot(locator) -> bytes:
        """A screenshot of the map, again if the image was replaced meanwhile: the page swaps
        the map's <img> whenever it redraws, which can detach the one being captured."""
        deadline = time.monotonic() + UI_TIMEOUT_MS / 1000
        while True:
            try:
                return locator.screenshot()
            except PlaywrightError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)

    port = _free_loopback_port()
    server = _Server(tmp_path / "viz.log", port)
    try:
        url = server.address(START_TIMEOUT_S)
        assert url == f"http://127.0.0.1:{port}/"
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS, timeout=60_000
            )
            try:
                page = browser.new_page(viewport={"width": 1400, "height": 1000})
                page.set_default_timeout(UI_TIMEOUT_MS)
                expect.set_options(timeout=UI_TIMEOUT_MS)
                page.goto(url, timeout=60_000)
                counter = page.get_by_text(re.compile(r"^Step: \d+$"))
                expect(counter).to_have_text("Step: 0", timeout=60_000)

                def steps() -> int:
                    return int(counter.inner_text().split(":")[1])

                # Step: one step.
                step_button = page.get_by_role("button", name="Step", exact=True)
                step_button.click()
                expect(counter).to_have_text("Step: 1")

                # The map shows the obstacles, in their colour.
                map_image = page.locator(".colony-map img")
                expect(map_image).to_be_visible()
                plain = shot(map_image)
                assert _share_of(plain, OBSTACLE_COLOR) > 0.05

                # Play runs the model; Pause stops it.
                page.get_by_role("button", name="▶").click()
                expect(counter).to_have_text(re.compile(r"^Step: ([4-9]|\d{2,})$"))
                page.get_by_role("button", name="❚❚").click()
                expect(step_button).to_be_enabled()  # disabled while playing
                paused_at = settled(steps)  # a step under way when Pause came may still land
                assert paused_at >= 4
                page.wait_for_timeout(1500)
                assert steps() == paused_at

                # Picking a forager lays its memory over the map.
                before = shot(map_image)
                page.locator(".colony-panel .v-select").click()
                page.get_by_role("option", name="3", exact=True).click()
                expect(page.locator(".colony-panel")).to_contain_text("explored area")
                expect(page.locator(".colony-panel")).to_contain_text("Forager 3")
                deadline = time.monotonic() + UI_TIMEOUT_MS / 1000
                while True:
                    after = shot(map_image)
                    if _changed_share(before, after) > 0.01 or time.monotonic() > deadline:
                        break
                    page.wait_for_timeout(200)
                assert _changed_share(before, after) > 0.01
                assert steps() == paused_at  # the map changed, the model did not
            finally:
                browser.close()
    finally:
        status = server.stop()
    assert status == 0, f"colony viz did not stop cleanly on SIGTERM ({status}):\n{server.text()}"
    assert not _listening(port), "the page server still listens after colony viz stopped"
