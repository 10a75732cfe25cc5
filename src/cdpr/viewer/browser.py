"""Headless Chromium driven over the DevTools protocol: load a page, wait, take a picture.

Used by ``cdpr view --screenshot`` and the browser tests.  Chromium is the system's
(Debian's ``chromium`` package; ``CDPR_CHROMIUM`` names another executable).  Its
software WebGL (SwiftShader) renders viser's scene without a GPU.  The protocol is
spoken over a WebSocket with the ``websockets`` package (a dependency of viser), to the
DevTools port Chromium picks itself on the loopback address.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

__all__ = ["BrowserError", "HeadlessBrowser", "find_chromium"]

_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

# viser's notices (e.g. "Software WebGL rendering detected") are hidden in pictures
_HIDE_NOTICES = ("(() => { const s = document.createElement('style'); "
                 "s.textContent = '.mantine-Notifications-root { display: none !important; }'; "
                 "document.head.appendChild(s); return true; })()")


class BrowserError(RuntimeError):
    """Chromium could not be found, started, or did not answer in time."""


def find_chromium() -> str | None:
    """The Chromium executable: ``$CDPR_CHROMIUM``, else the first of chromium,
    chromium-browser, google-chrome on PATH; None when there is none."""
    env = os.environ.get("CDPR_CHROMIUM")
    if env:
        return env if Path(env).is_file() or shutil.which(env) else None
    for name in _NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


class HeadlessBrowser:
    """One headless Chromium with one page; a context manager that always ends it.

    ``open(url)`` loads a page, ``screenshot()`` returns PNG bytes of the viewport
    (``width`` x ``height`` CSS pixels), ``text()`` the page's visible text,
    ``evaluate(js)`` a JavaScript value.  Every wait is bounded by ``timeout`` (s).
    """

    def __init__(self, width: int = 1280, height: int = 800, timeout: float = 60.0,
                 executable: str | None = None) -> None:
        exe = executable or find_chromium()
        if exe is None:
            raise BrowserError("no Chromium found (install Debian's 'chromium' package, or set CDPR_CHROMIUM)")
        self.width, self.height, self.timeout = int(width), int(height), float(timeout)
        self._dir = tempfile.mkdtemp(prefix="cdpr-chromium-")
        args = [exe, "--headless=new", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0", f"--user-data-dir={self._dir}",
                f"--window-size={self.width},{self.height}", "--no-first-run", "--no-default-browser-check",
                "--disable-extensions", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--hide-scrollbars", "--mute-audio", "about:blank"]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            args.insert(1, "--no-sandbox")  # Chromium refuses to run as root with its sandbox
        self._proc: subprocess.Popen | None = subprocess.Popen(
            args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self._ws: Any = None
        self._id = 0
        try:
            self._connect()
        except BaseException:
            self.close()
            raise

    # --- protocol ------------------------------------------------------------
    def _connect(self) -> None:
        from websockets.sync.client import connect

        port_file = Path(self._dir) / "DevToolsActivePort"
        deadline = time.monotonic() + self.timeout
        port = None
        while time.monotonic() < deadline:
            if self._proc is not None and self._proc.poll() is not None:
                raise BrowserError(f"Chromium exited at start (status {self._proc.returncode})")
            try:
                first = port_file.read_text().split()
                if first:
                    port = int(first[0])
                    break
            except (OSError, ValueError):
                pass
            time.sleep(0.05)
        if port is None:
            raise BrowserError(f"Chromium did not open its DevTools port within {self.timeout:g} s")
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=self.timeout) as f:
            targets = json.load(f)
        pages = [t for t in targets if t.get("type") == "page"]
        if not pages:
            raise BrowserError("Chromium has no page to drive")
        self._ws = connect(pages[0]["webSocketDebuggerUrl"], max_size=256 * 2**20, open_timeout=self.timeout)
        self.call("Emulation.setDeviceMetricsOverride", width=self.width, height=self.height,
                  deviceScaleFactor=1, mobile=False)

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one DevTools command and return its result (events in between are dropped)."""
        if self._ws is None:
            raise BrowserError("the browser is closed")
        self._id += 1
        self._ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        deadline = time.monotonic() + self.timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError(f"Chromium did not answer {method} within {self.timeout:g} s")
            msg = json.loads(self._ws.recv(timeout=left))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise BrowserError(f"{method}: {msg['error'].get('message', msg['error'])}")
                return msg.get("result", {})

    # --- page ------------------------------------------------------------------
    def open(self, url: str) -> None:
        """Load ``url`` in the page."""
        self.call("Page.navigate", url=url)

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page."""
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        return r.get("result", {}).get("value")

    def text(self) -> str:
        """The page's visible text."""
        value = self.evaluate("document.body ? document.body.innerText : ''")
        return value if isinstance(value, str) else ""

    def hide_notices(self) -> None:
        """Hide the page's pop-up notices (viser's software-rendering notice) from pictures."""
        self.evaluate(_HIDE_NOTICES)

    def screenshot(self) -> bytes:
        """PNG bytes of the viewport."""
        r = self.call("Page.captureScreenshot", format="png")
        return base64.b64decode(r["data"])

    def stable_screenshot(self, settle: float = 0.4, tries: int = 60) -> bytes:
        """A screenshot once two in a row, ``settle`` s apart, are the same picture."""
        prev = self.screenshot()
        for _ in range(tries):
            time.sleep(settle)
            cur = self.screenshot()
            if cur == prev:
                return cur
            prev = cur
        return prev

    def close(self) -> None:
        """End Chromium and remove its profile folder (the page is left first, so its
        connections close cleanly)."""
        if self._ws is not None:
            try:
                self.timeout = min(self.timeout, 5.0)
                self.call("Page.navigate", url="about:blank")
            except Exception:  # noqa: BLE001 - a browser that no longer answers is ended below
                pass
            try:
                self._ws.close()
            except Exception:  # noqa: BLE001 - closing a dead connection
                pass
            self._ws = None
        if self._proc is not None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(timeout=10)
            self._proc = None
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> "HeadlessBrowser":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
