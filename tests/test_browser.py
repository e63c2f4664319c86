"""The Rerun log in a real browser: ``pushsim view RUN --web`` serves a run, headless
Chromium opens it, and the screenshot shows the 3-D view and the plots.

Chromium is Debian's ``chromium`` package (``.ci/run`` installs it when missing), driven
through Playwright with that executable: nothing is downloaded. Off-machine requests
(the viewer's web font and its examples list) are refused, so the page loads as on an
offline CI machine; every other console error fails the test. The screenshot is kept in
the run's folder and in ``runs/ci/viewer.png`` of the checkout (the CI artifact).
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SIZE = (1600, 1000)  # the browser window [px]
LOAD_TIMEOUT = 180.0  # [s] for the viewer to show the recording (software GL, loaded CI)
MIN_DARK = 0.005  # share of the 3-D view that is the robot (1.5 % in docs/viewer.png)
MIN_SERIES = 5e-4  # share of a plot in colour: its legend's dots alone are about 1e-3

pytestmark = [pytest.mark.skipif(
    CHROMIUM is None and not os.environ.get("CI"),
    reason="no chromium here (Debian: apt-get install chromium); CI installs it"),
    pytest.mark.slow]  # a browser and a served run: not in the fast tier


def _as_in_a_terminal() -> None:
    """Ctrl-C's default in the child, as in a terminal: a shell starting the suite in the
    background (``cmd &`` without job control) leaves SIGINT ignored in every process it
    starts, and Python then never turns SIGINT into KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _serve(run_dir: Path) -> tuple[subprocess.Popen, str]:
    """``pushsim view RUN --web`` on free ports; the process and the URL it printed.

    The process leads its own group: a failed test kills the group, server and all
    (:func:`_kill`), rather than leave the server taking a core from the rest of the suite.
    """
    proc = subprocess.Popen([sys.executable, "-m", "pushsim", "view", str(run_dir), "--web",
                             "--port", "0", "--grpc-port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "COLUMNS": "400"}, start_new_session=True,
                            preexec_fn=_as_in_a_terminal)  # noqa: PLW1509 (one signal call)
    assert proc.stdout is not None
    deadline = time.monotonic() + 120.0
    try:
        for line in proc.stdout:
            if line.startswith("open http"):
                return proc, line.split()[1]
            assert time.monotonic() < deadline, "no URL printed"
        raise AssertionError(f"pushsim view --web exited ({proc.wait()}) without a URL")
    except BaseException:
        _kill(proc)
        raise


def _kill(proc: subprocess.Popen) -> None:
    """Kill ``pushsim view`` and the server it started (which leads its own group)."""
    kids: list[int] = []
    for task in Path(f"/proc/{proc.pid}/task").glob("*"):
        with contextlib.suppress(OSError):
            kids += [int(pid) for pid in (task / "children").read_text().split()]
    for pid in [*kids, proc.pid]:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGKILL)
    proc.wait()


def _regions(shot: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """The 3-D view and the first tab's three plots, from the blueprint's layout: the
    3-D view in the left 3/5 under the top bar, the plots stacked in the right 2/5."""
    h, w, _ = shot.shape
    top, bottom = int(0.08 * h), int(0.95 * h)
    view = shot[top:bottom, int(0.01 * w):int(0.58 * w)]
    right = shot[top:bottom, int(0.62 * w):int(0.98 * w)]
    bands = np.array_split(right, 3, axis=0)
    return view, bands


def _series_share(band: np.ndarray) -> float:
    """Share of a plot's pixels in colour (its series and their legend; the viewer's own
    chrome is grey): lines drawn over each other blend, so saturation, not the hue."""
    rgb = band.astype(int)
    return float(np.mean(rgb.max(axis=2) - rgb.min(axis=2) > 60))


def _dark_share(view: np.ndarray) -> float:
    """Share of the 3-D view darker than the floor and sky: the robot's geometry."""
    return float(np.mean(view.astype(float).mean(axis=2) < 110))


def _shown(shot: np.ndarray) -> bool:
    """Every plot drawn and the robot in the 3-D view: on a loaded machine the viewer
    still ingests the log for minutes, the plots first and the robot's parts one by one
    (a screenshot then showed a leg apart from the pelvis, 0.48 % dark)."""
    view, bands = _regions(shot)
    return all(_series_share(b) > MIN_SERIES for b in bands) and \
        _dark_share(view) > MIN_DARK


@pytest.mark.shared_run("walk_forward")
def test_the_web_viewer_shows_the_run_in_chromium(shared_run):
    if CHROMIUM is None:
        pytest.fail("CI: no chromium (.ci/run installs Debian's chromium package)")
    from PIL import Image
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
    from playwright.sync_api import sync_playwright

    result = shared_run("walk_forward")
    run_dir = result.out
    proc, url = _serve(run_dir)
    host = urlparse(url).hostname
    problems: list[str] = []
    blocked: list[str] = []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=[
                "--no-sandbox", "--disable-dev-shm-usage", "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader"])
            page = browser.new_page(viewport={"width": SIZE[0], "height": SIZE[1]})

            def route(r):
                if urlparse(r.request.url).hostname == host:
                    r.continue_()
                else:  # offline, as on CI
                    blocked.append(r.request.url)
                    r.abort()

            def console(m):
                off = urlparse(m.location.get("url", "")).hostname not in (host, None, "")
                if m.type == "error" and not (off and m.location.get("url") in blocked):
                    problems.append(f"console: {m.text}")

            page.route("**/*", route)
            page.on("console", console)
            page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
            page.goto(url)
            deadline = time.monotonic() + LOAD_TIMEOUT
            while True:
                page.wait_for_timeout(5000)
                try:  # a page still decoding the log on a loaded machine can take > 30 s
                    png = page.screenshot()
                except PlaywrightTimeout:
                    if time.monotonic() > deadline:
                        raise
                    continue
                shot = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
                if _shown(shot) or time.monotonic() > deadline:
                    page.wait_for_timeout(3000)  # the 3-D view's last frames
                    png = page.screenshot(timeout=1e3 * LOAD_TIMEOUT)
                    break
            browser.close()
    finally:
        proc.send_signal(signal.SIGINT)  # what Ctrl-C does
        try:
            code = proc.wait(30)
        except subprocess.TimeoutExpired:
            _kill(proc)
            raise
    for folder in (run_dir, REPO_ROOT / "runs" / "ci"):
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "viewer.png").write_bytes(png)
    shot = np.asarray(Image.open(run_dir / "viewer.png").convert("RGB"))
    view, bands = _regions(shot)
    grey = view.astype(float).mean(axis=2)
    assert problems == [], problems
    assert grey.var() > 300.0, f"3-D view blank: grey variance {grey.var():.0f}"
    assert _dark_share(view) > MIN_DARK, "3-D view: no robot (no dark geometry)"
    shares = [_series_share(b) for b in bands]
    assert all(s > MIN_SERIES for s in shares), f"plots without series: {shares}"
    assert code == 0, "Ctrl-C did not stop `pushsim view --web` cleanly"
    assert proc.stdout is not None and "stopped" in proc.stdout.read()
