"""Fixtures of the dashboard tests: the real server as a subprocess, headless chromium.

The browser fixtures skip (with the reason) where Playwright or a chromium binary is
missing; ``playwright install`` is never run (the machines are offline), the Debian
chromium at ``/usr/bin/chromium`` is used instead.
"""

from __future__ import annotations

import asyncio
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlparse

import pytest

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("RECS_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-background-networking",
                 # Software WebGL draws every frame of the 3D view on the CPU, and viser's
                 # page draws even an idle view (a 1 Hz heartbeat): at 1600×1000 that cost
                 # the GPU process 2.1 core-seconds per 4 s idle, half of it multisampling
                 # (1.07 without; 0.11 with the canvas hidden); four dashboard tests
                 # took 119-123 core-s with this flag against 126-129 without it
                 # (interleaved, benchmarks/suite_cpu.py). No test reads an edge's
                 # pixels, so the tests' browser draws without antialiasing.
                 "--webgl-antialiasing-mode=none"]
# The 3D view's pixel ratio in the tests' pages (viser's own ``?fixedDpr`` parameter,
# which the dashboard leaves to the viewer: app.scenario.VIEWER_PARAMETERS). Software
# WebGL's cost of a frame is its pixels: the 8 s after a page's load cost 4.5–5.6
# core-s at the ratio 1 and 2.8–3.6 at 0.5 (1600×1000, seven interleaved pairs, the CPU
# of chromium's processes; benchmarks/page_cpu.py measures it). The page's layout, its
# text and its CSS pixels are the same at either ratio; a test that reads the 3D view's
# drawn pixels opens its page with ``pixel_ratio=1``. RECS_TEST_PIXEL_RATIO overrides it
# (1: as a desktop screen).
PIXEL_RATIO = float(os.environ.get("RECS_TEST_PIXEL_RATIO", "0.5"))
READY_TEXT = "RECS Explorer ready at"
LOCAL_HOSTS = {"127.0.0.1", "localhost", "[::1]", "::1"}
# How long a browser test waits for the event that proves a step (a revision stamp, a
# message, a DOM state) before it fails. Generous: on a loaded two-core machine (the
# suite beside a CPU hog, benchmarks/loaded_suite.sh) an update that takes 0.2 s alone
# can take ten; a wait that ends on its event costs nothing when the event is early.
# RECS_TEST_WAIT_SCALE multiplies every such timeout (e.g. 2 on a very slow machine).
WAIT_SCALE = float(os.environ.get("RECS_TEST_WAIT_SCALE", "1") or 1)
WAIT_S = 60.0 * WAIT_SCALE
"""The default wait for an event [s] (also Playwright's default for every action)."""


def free_port() -> int:
    """A TCP port that was free a moment ago on 127.0.0.1."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@dataclass
class DashboardServer:
    """A running ``python -m app`` subprocess and its combined log."""

    process: subprocess.Popen
    port: int
    log_path: Path

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def log(self) -> str:
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def stop(self, timeout: float = 15.0) -> int:
        """SIGTERM, then wait; the exit status (killed and -9 if it hangs)."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
                return -9
        return self.process.returncode


def wait_until(page, predicate, what: str, timeout_s: float = WAIT_S,
               poll_ms: int = 50):
    """Wait until ``predicate()`` (a check of what the page received or shows, made in
    this process) is true; the value. ``page.wait_for_timeout`` between checks lets
    Playwright deliver the page's events (websocket frames) meanwhile. Fails with
    ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}")
        page.wait_for_timeout(poll_ms)


def click_if_shown(page, label: str) -> bool:
    """Click the button labelled ``label`` if the page shows one now, in one step in the
    page (checking first and clicking after raced a playback that ended between the
    two: the click then waited for a button that was gone); whether it was there."""
    return page.evaluate("""(label) => { const b = [...document.querySelectorAll('button')]
        .find(e => e.textContent.trim() === label && e.offsetParent !== null);
        if (b) b.click(); return Boolean(b); }""", label)


def start_server(env: dict[str, str] | None = None, timeout: float = 90.0 * WAIT_SCALE,
                 port: int | None = None) -> DashboardServer:
    """Start the dashboard on a free port and wait for its ready line."""
    port = free_port() if port is None else port
    log_dir = Path(tempfile.mkdtemp(prefix="recs-dashboard-"))
    log_path = log_dir / "server.log"
    full_env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
    with open(log_path, "w", encoding="utf-8") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "app", "--port", str(port)], cwd=REPO, env=full_env,
            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    server = DashboardServer(process=process, port=port, log_path=log_path)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if READY_TEXT in server.log():
            return server
        if process.poll() is not None:
            raise RuntimeError(f"dashboard exited with {process.returncode}:\n{server.log()}")
        time.sleep(0.1)
    server.stop()
    raise RuntimeError(f"dashboard not ready after {timeout} s:\n{server.log()}")


@pytest.fixture(scope="session")
def dashboard_server():
    """The real server for the whole session; at the end, SIGTERM must stop it cleanly."""
    server = start_server()
    yield server
    status = server.stop()
    log = server.log()
    assert status == 0, f"server exit status {status}:\n{log}"
    assert "Traceback" not in log, log
    assert "recs.serve: stopped" in log, log


def _chromium_skip_reason() -> str | None:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "Playwright is not installed (pip install playwright)"
    if not (Path(CHROMIUM).is_file() or shutil.which(CHROMIUM)):
        return f"no chromium at {CHROMIUM} (apt-get install chromium, or set RECS_CHROMIUM)"
    return None


@pytest.fixture(scope="session")
def browser():
    """Headless Debian chromium driven by Playwright (skips where there is none)."""
    reason = _chromium_skip_reason()
    if reason is not None:
        if os.environ.get("RECS_REQUIRE_BROWSER"):  # CI: a missing browser is a failure
            pytest.fail(f"RECS_REQUIRE_BROWSER is set but {reason}")
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@dataclass
class PageRecord:
    """What a page did: console errors, page errors, every request URL."""

    console_errors: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)
    urls: list[str] = field(default_factory=list)

    def foreign_urls(self) -> list[str]:
        """Requests (and websockets) that left this machine."""
        out = []
        for url in self.urls:
            parsed = urlparse(url)
            if parsed.scheme in ("data", "blob", "about", "chrome-error"):
                continue
            if parsed.hostname not in LOCAL_HOSTS:
                out.append(url)
        return out


def open_page(browser, url: str, viewport=(1600, 1000), pixel_ratio: float = PIXEL_RATIO):
    """A fresh context and page on ``url``, recording errors and requests; the 3D view
    drawn at ``pixel_ratio`` (see :data:`PIXEL_RATIO`)."""
    context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]},
                                  accept_downloads=True)
    context.set_default_timeout(WAIT_S * 1e3)  # every action and locator wait
    page = context.new_page()
    record = PageRecord()
    page.on("console", lambda msg: record.console_errors.append(msg.text)
            if msg.type == "error" else None)
    page.on("pageerror", lambda err: record.page_errors.append(str(err)))
    page.on("request", lambda request: record.urls.append(request.url))
    page.on("websocket", lambda ws: record.urls.append(ws.url))
    page.goto(with_pixel_ratio(url, pixel_ratio))
    return context, page, record


def with_pixel_ratio(url: str, pixel_ratio: float) -> str:
    """``url`` with viser's ``fixedDpr`` parameter added to its query (a test asks for
    its ratio through :func:`open_page`'s ``pixel_ratio``, never in ``url``)."""
    parts = urlparse(url)
    assert "fixedDpr=" not in parts.query, f"give open_page pixel_ratio=, not {url}"
    query = f"{parts.query}&" if parts.query else ""
    return parts._replace(query=f"{query}fixedDpr={pixel_ratio:g}").geturl()


@pytest.fixture
def dashboard(browser, dashboard_server):
    """A new browser context on the dashboard: ``(page, record)``."""
    context, page, record = open_page(browser, dashboard_server.url)
    yield page, record
    context.close()


# -- a viser server in the test process, and a stand-in for a browser's client ------------


class StandInCamera:
    """The parts of a ``viser.CameraHandle`` the dashboard uses, before any report."""

    fov = math.radians(75.0)

    def __init__(self, aspect: float = 1.3, position=(0.0, 0.0, 10.0),
                 look_at=(0.0, 0.0, 0.0)) -> None:
        self.aspect = aspect
        self.position = position
        self.look_at = look_at
        self.up_direction = (0.0, 0.0, 1.0)

    def on_update(self, callback) -> None:
        pass


class StandInClient:
    """The parts of a ``viser.ClientHandle`` a session, panel or 3D mode uses, on the
    server's own API; file downloads are kept in :attr:`downloads`."""

    def __init__(self, server, client_id: int = 99, camera: StandInCamera | None = None):
        self._server = server
        self.client_id = client_id
        self.gui, self.scene = server.gui, server.scene
        self.camera = camera if camera is not None else StandInCamera()
        self.downloads: dict[str, bytes] = {}

    def atomic(self):
        return self._server.atomic()

    def flush(self) -> None:
        self._server.flush()

    def send_file_download(self, filename, content, save_immediately=False) -> None:
        self.downloads[filename] = content


@pytest.fixture(scope="module")
def viser_server():
    """A viser server on a free loopback port, for one test module."""
    import contextlib
    import io

    import viser

    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield server
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def run_coro(coro, timeout: float = 30.0):
    """Run ``coro`` to completion on a fresh event loop in a thread of its own, within
    ``timeout`` [s] (Playwright's sync API keeps a loop running in the main thread once
    the browser tests have run); its exception is raised in the test's thread."""
    out: dict = {}

    def target():
        try:
            out["value"] = asyncio.run(asyncio.wait_for(coro, timeout))
        except BaseException as err:  # re-raised in the test's thread
            out["error"] = err

    thread = threading.Thread(target=target)
    thread.start()
    thread.join(timeout + 30)
    if "error" in out:
        raise out["error"]
    return out["value"]
