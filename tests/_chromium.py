"""Headless Chromium driven over the DevTools protocol (``--remote-debugging-pipe``), for tests.

Every call is bounded by a deadline and the browser is always killed, so a test cannot hang. The
browser has no network: every host name resolves to nothing and the proxy is a closed port.
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import os
import queue
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--no-first-run",
    "--no-default-browser-check",
    "--mute-audio",
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
    "--proxy-server=127.0.0.1:9",
    "--remote-debugging-pipe",
)


class BrowserError(RuntimeError):
    """The browser failed, or did not answer before the deadline."""


class Chromium:
    """One headless browser with one page, used as a context manager.

    Args:
        timeout: the whole session's wall-clock budget [s].
        width: the viewport width [px].
        height: the viewport height [px].
    """

    def __init__(self, timeout: float = 60.0, width: int = 1200, height: int = 700) -> None:
        if CHROMIUM is None:
            raise BrowserError("chromium is not installed")
        self.deadline = time.monotonic() + timeout
        self.size = (width, height)
        self.requests: list[str] = []
        self.errors: list[str] = []
        self._profile = tempfile.mkdtemp(prefix="ctkit-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()

        def wire_pipes() -> None:  # in the child: the protocol wants fds 3 (in) and 4 (out)
            incoming, outgoing = os.dup(to_browser_r), os.dup(from_browser_w)
            os.dup2(incoming, 3)
            os.dup2(outgoing, 4)
            for fd in (3, 4):  # dup2 onto itself keeps close-on-exec: clear it
                os.set_inheritable(fd, True)

        self._process = subprocess.Popen(
            [CHROMIUM, *FLAGS, f"--user-data-dir={self._profile}", "about:blank"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            preexec_fn=wire_pipes,
            close_fds=False,
            start_new_session=True,
        )
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._messages: queue.Queue[dict[str, Any]] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self._next_id = 0
        self._session: str | None = None

    # ------------------------------------------------------------------ protocol
    def _read(self) -> None:
        buffer = b""
        while True:
            try:
                chunk = os.read(self._from_browser, 1 << 20)
            except OSError:
                return
            if not chunk:
                return
            buffer += chunk
            *messages, buffer = buffer.split(b"\0")
            for message in messages:
                self._messages.put(json.loads(message))

    def _remaining(self) -> float:
        left = self.deadline - time.monotonic()
        if left <= 0:
            raise BrowserError("the browser session ran out of time")
        return left

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one protocol command (to the page once attached) and wait for its answer."""
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params}
        if self._session is not None and not method.startswith("Target."):
            message["sessionId"] = self._session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        while True:
            try:
                answer = self._messages.get(timeout=self._remaining())
            except queue.Empty:
                raise BrowserError(f"no answer to {method}") from None
            event = answer.get("method")
            if event == "Network.requestWillBeSent":
                self.requests.append(answer["params"]["request"]["url"])
            elif event == "Runtime.exceptionThrown":
                details = answer["params"]["exceptionDetails"]
                self.errors.append(str(details.get("exception", {}).get("description", details)))
            if answer.get("id") == self._next_id:
                if "error" in answer:
                    raise BrowserError(f"{method}: {answer['error']}")
                return answer.get("result", {})

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (promises are awaited)."""
        answer = self.call(
            "Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True
        )
        if "exceptionDetails" in answer:
            raise BrowserError(f"{expression}: {answer['exceptionDetails']}")
        return answer["result"].get("value")

    # ------------------------------------------------------------------ page
    def open(self, url: str, ready: str, poll: float = 0.1) -> None:
        """Open ``url`` in a new page and wait until the expression ``ready`` is true."""
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self._session = self.call("Target.attachToTarget", targetId=target, flatten=True)[
            "sessionId"
        ]
        self.call("Network.enable")
        self.call("Page.enable")
        self.call("Runtime.enable")
        width, height = self.size
        self.call(
            "Emulation.setDeviceMetricsOverride",
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )
        self.call("Page.navigate", url=url)
        while not self.evaluate(f"Boolean({ready})"):
            if self.errors:
                raise BrowserError(f"{url}: {self.errors}")
            self._remaining()
            time.sleep(poll)

    def next_frames(self, count: int = 2) -> None:
        """Wait until the page has rendered ``count`` more animation frames."""
        self.evaluate(
            f"new Promise((done) => {{ let n = {count}; const step = () => "
            "(--n > 0 ? requestAnimationFrame(step) : done(true)); requestAnimationFrame(step); })"
        )

    def screenshot(self) -> np.ndarray:
        """The page as an RGB array ``(height, width, 3)``."""
        from PIL import Image

        data = self.call("Page.captureScreenshot", format="png")["data"]
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Kill the browser and remove its profile."""
        with contextlib.suppress(ProcessLookupError):  # the browser leads its process group
            os.killpg(self._process.pid, signal.SIGKILL)  # so its renderers end with it
        try:
            self._process.wait(timeout=10)
        finally:
            for fd in (self._to_browser, self._from_browser):
                with contextlib.suppress(OSError):
                    os.close(fd)
            shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def file_url(path: Path) -> str:
    """The ``file://`` URL of a local file."""
    return path.resolve().as_uri()
