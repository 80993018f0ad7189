"""The interactive page in a real browser: ``colony viz`` served on loopback, driven with
Playwright in Debian's Chromium (never a downloaded browser build).

One test, in the order a person would go: the page loads at step 0, with no tab bar, its
sliders showing their numbers and the seed a number field; Step advances the counter; the map
shows the obstacles; Play runs at its default speed (at least `MIN_STEPS_PER_S` model steps and
`MIN_FRAMES_PER_S` map frames a second, measured here, printed with ``-s``) and Pause stops
it; a click on a forager lays its memory over the map around it, and the map zooms to it; a
changed seed says it waits for Reset, until Reset; the server stops on SIGTERM to its process
group. Every wait is bounded.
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

from colony.community.agents import ForagerState
from colony.viz.app import MAP_HEIGHT_PX
from colony.viz.draw import CAPSULE_COLOR, FORAGER_STATE_COLORS, OBSTACLE_COLOR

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

    def __init__(self, log: Path, port: int, scenario: Path):
        self.log = log
        self.port = port
        self._log_file = log.open("w")
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "colony",
                "viz",
                str(scenario),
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


def _blend(color: str, alpha: float) -> str:
    """`color` at `alpha` over white (a translucent fill on the white map)."""
    rgb = np.array(mcolors.to_rgb(color))
    return mcolors.to_hex(alpha * rgb + (1 - alpha) * np.ones(3))


def _forager_pixel(png: bytes, color: str, tol: int = 25) -> tuple[int, int]:
    """A pixel at the centre of a forager's dot of `color`: its 3 x 3 neighbourhood is all that
    colour (a trail, a line a pixel wide and paler, has no such pixel)."""
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    target = np.array([round(255 * c) for c in mcolors.to_rgb(color)], dtype=np.int16)
    mask = np.abs(rgb - target).max(axis=-1) <= tol
    core = mask.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            core &= np.roll(np.roll(mask, dy, axis=0), dx, axis=1)
    ys, xs = np.nonzero(core[2:-2, 2:-2])
    assert len(xs), f"no forager dot of colour {color} on the map"
    return int(xs[len(xs) // 2]) + 2, int(ys[len(ys) // 2]) + 2


def _share_near(png: bytes, color: str, at: tuple[int, int], half: int, tol: int = 14) -> float:
    """`_share_of` in the square of side 2 `half` around pixel `at`."""
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    x, y = at
    box = rgb[max(0, y - half) : y + half, max(0, x - half) : x + half]
    target = np.array([round(255 * c) for c in mcolors.to_rgb(color)], dtype=np.int16)
    return float((np.abs(box - target).max(axis=-1) <= tol).mean())


def _any_forager_pixel(png: bytes) -> tuple[int, int]:
    """The centre of a forager's dot of any state's colour (exploring ones first)."""
    colors = [FORAGER_STATE_COLORS[ForagerState.EXPLORE], *FORAGER_STATE_COLORS.values()]
    for color in dict.fromkeys(colors):
        try:
            return _forager_pixel(png, color)
        except AssertionError:
            continue
    raise AssertionError("no forager dot of any state's colour on the map")


# Play, by default, on the quickstart scenario (20 foragers): issue 17's targets.
MIN_STEPS_PER_S = 20.0
# Issue 17's target: the map redrawn at least 5 times a second while playing. Measured here: 6.8
# (with 234 steps/s) at a load average of 4; under a load average of 14 the page showed 4, each
# frame costing the server about 200 ms there.
MIN_FRAMES_PER_S = 5.0
PLAY_WARM_UP_MS = 1500  # the page measures the model's step time before it strides
PLAY_MEASURE_MS = 4000

# Counts the map's redraws as the browser shows them: a new image source is a new frame.
_COUNT_FRAMES = """() => {
  window.__colonyFrames = 0;
  let last = null;
  window.__colonyTimer = setInterval(() => {
    const img = document.querySelector('.colony-map img');
    const src = img ? img.src : null;
    if (src !== last) { window.__colonyFrames += 1; last = src; }
  }, 10);
}"""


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
    # The quickstart scenario as it is but for its end: on a quiet machine Play runs several
    # hundred steps a second, and the run would end (its 1,500 steps, or all 150 units of food
    # home by step ~3,400) while Play is measured, which disables the Pause button.
    text = (REPO / "scenarios" / "quickstart.toml").read_text()
    ends = {"\nsteps = 1500\n": "\nsteps = 100000\n", "\nquantity = 25\n": "\nquantity = 100000\n"}
    for old, new in ends.items():
        assert old in text
        text = text.replace(old, new)
    scenario = tmp_path / "quickstart.toml"
    scenario.write_text(text)
    server = _Server(tmp_path / "viz.log", port, scenario)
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
                expect(page.get_by_role("tab")).to_have_count(0)  # no "PAGE 0" tab bar

                def steps() -> int:
                    return int(counter.inner_text().split(":")[1])

                # Every slider shows its number; the seed is a number field.
                expect(page.locator(".colony-label")).to_have_text(["Foragers", "View radius"])
                values = page.locator(".colony-value")
                expect(values).to_have_text(["20", "40"])
                for i in range(2):
                    expect(values.nth(i)).to_be_visible()
                seed = page.get_by_label("Seed")
                expect(seed).to_have_value("7")
                expect(seed).to_be_editable()  # typed, not slid: any whole number 0 or more

                # Step: one step.
                step_button = page.get_by_role("button", name="Step", exact=True)
                step_button.click()
                expect(counter).to_have_text("Step: 1")

                # The map shows the obstacles, in their colour.
                map_image = page.locator(".colony-map img")
                expect(map_image).to_be_visible()
                plain = shot(map_image)
                assert _share_of(plain, OBSTACLE_COLOR) > 0.05

                # Play runs the model at its default speed; Pause stops it.
                page.evaluate(_COUNT_FRAMES)
                page.get_by_role("button", name="▶").click()
                page.wait_for_timeout(PLAY_WARM_UP_MS)
                s0, f0, t0 = steps(), page.evaluate("window.__colonyFrames"), time.monotonic()
                page.wait_for_timeout(PLAY_MEASURE_MS)
                s1, f1, t1 = steps(), page.evaluate("window.__colonyFrames"), time.monotonic()
                page.get_by_role("button", name="❚❚").click()
                step_rate, frame_rate = (s1 - s0) / (t1 - t0), (f1 - f0) / (t1 - t0)
                print(f"Play: {step_rate:.1f} model steps/s, {frame_rate:.1f} map frames/s")
                assert step_rate >= MIN_STEPS_PER_S, f"Play ran {step_rate:.1f} steps/s"
                assert frame_rate >= MIN_FRAMES_PER_S, f"the map redrew {frame_rate:.1f}/s"
                expect(step_button).to_be_enabled()  # disabled while playing
                paused_at = settled(steps)  # a frame under way when Pause came may still land
                page.wait_for_timeout(1000)
                assert steps() == paused_at

                # A click on a forager picks it and lays its memory over the map around it.
                before = shot(map_image)
                # Whatever state the run has reached (on a quiet machine Play runs past a
                # thousand steps, when no forager may be exploring any more).
                at = _any_forager_pixel(before)
                map_image.click(position={"x": at[0], "y": at[1]})
                panel = page.locator(".colony-panel")
                expect(panel).to_contain_text(re.compile(r"Forager \d+"))
                expect(panel).to_contain_text("explored area")
                explored = _blend(CAPSULE_COLOR, 0.4)
                assert _share_near(before, explored, at, 40) < 0.02
                deadline = time.monotonic() + UI_TIMEOUT_MS / 1000
                while True:
                    after = shot(map_image)
                    if _share_near(after, explored, at, 40) > 0.1 or time.monotonic() > deadline:
                        break
                    page.wait_for_timeout(200)
                assert _share_near(after, explored, at, 40) > 0.1
                assert steps() == paused_at  # the map changed, the model did not

                # Zoom to it: a square map around the forager, its memory larger.
                page.get_by_text("Zoom to it").click()
                expect(map_image).to_have_attribute("width", str(MAP_HEIGHT_PX))
                expect(map_image).to_have_attribute("height", str(MAP_HEIGHT_PX))
                # The zoomed image can land a frame after its size (as the overlay does above).
                unzoomed = _share_of(after, explored, tol=14)
                deadline = time.monotonic() + UI_TIMEOUT_MS / 1000
                while True:
                    zoomed = shot(map_image)
                    if _share_of(zoomed, explored, tol=14) > unzoomed:
                        break
                    if time.monotonic() > deadline:
                        break
                    page.wait_for_timeout(200)
                assert _share_of(zoomed, explored, tol=14) > unzoomed

                # A change of a control says it waits for Reset, until Reset.
                pending = page.locator(".colony-pending")
                expect(pending).to_have_count(0)
                seed.fill("8")
                expect(pending).to_contain_text("Seed")
                expect(pending).to_contain_text("Reset")
                page.get_by_role("button", name="Reset", exact=True).click()
                expect(pending).to_have_count(0)
                expect(counter).to_have_text("Step: 0")
                expect(panel).to_contain_text("seed 8")
            finally:
                browser.close()
    finally:
        status = server.stop()
    assert status == 0, f"colony viz did not stop cleanly on SIGTERM ({status}):\n{server.text()}"
    assert not _listening(port), "the page server still listens after colony viz stopped"
