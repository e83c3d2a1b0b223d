"""`ViewerServer`: ctkit's own meshcat server process, on 127.0.0.1, stopped when done.

meshcat 0.3.2's ``Visualizer()`` starts a server that listens on every interface, and its
``close()`` fails; ctkit starts :mod:`ctkit.viewer._serve` instead and ends that process itself
(on :meth:`ViewerServer.stop`, on leaving a ``with`` block, and at interpreter exit).
"""

from __future__ import annotations

import atexit
import os
import selectors
import subprocess
import sys
import time

from ctkit._closing import Closing
from ctkit.exceptions import CtkitError

__all__ = ["ViewerServer", "ViewerServerError"]


class ViewerServerError(CtkitError, RuntimeError):
    """The meshcat server did not start."""


class ViewerServer(Closing):
    """A meshcat server subprocess listening on 127.0.0.1.

    Args:
        timeout: how long to wait for the server to report its URLs [s].

    Attributes:
        zmq_url: where a ``meshcat.Visualizer`` sends its commands (``tcp://127.0.0.1:...``).
        web_url: the page a browser opens (``http://127.0.0.1:.../static/``).

    Raises:
        ViewerServerError: the server exited or stayed silent for ``timeout`` seconds.
    """

    def __init__(self, timeout: float = 20.0) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "ctkit.viewer._serve"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        atexit.register(self.stop)
        try:
            urls = self._read_urls(timeout)
        except BaseException:
            self.stop()
            raise
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]

    def _read_urls(self, timeout: float) -> dict[str, str]:
        """The ``key=value`` lines the server prints first, read without blocking past timeout."""
        stdout = self.process.stdout
        if stdout is None:
            raise ViewerServerError("the meshcat server has no output pipe")
        deadline = time.monotonic() + timeout
        text, found = "", {}
        with selectors.DefaultSelector() as selector:
            selector.register(stdout, selectors.EVENT_READ)
            while "zmq_url" not in found or "web_url" not in found:
                left = deadline - time.monotonic()
                if left <= 0 or not selector.select(left):
                    raise ViewerServerError(f"the meshcat server gave no URLs in {timeout:g} s")
                chunk = os.read(stdout.fileno(), 4096)
                if not chunk:
                    raise ViewerServerError(
                        f"the meshcat server exited with status {self.process.wait()}"
                    )
                text += chunk.decode("utf-8", "replace")
                for line in text.splitlines():
                    key, _, value = line.strip().partition("=")
                    if value:
                        found[key] = value
        return found

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self.process.poll() is None

    def stop(self) -> None:
        """End the server process (terminate, then kill after 5 s); idempotent."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
        atexit.unregister(self.stop)

    close = stop
