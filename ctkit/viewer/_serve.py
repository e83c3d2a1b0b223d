"""``python -m ctkit.viewer._serve``: meshcat's server, listening on 127.0.0.1 only.

meshcat 0.3.2's server binds its ZMQ socket to 127.0.0.1 but its HTTP/websocket port to every
interface; this one passes the loopback address to that ``listen`` too. It prints ``zmq_url=...``
and ``web_url=...`` on its first two lines, like meshcat's own server, and also answers a
``clients`` request with the number of connected browsers (meshcat's ``wait`` blocks until one
connects).
"""

from __future__ import annotations

import os
from typing import Any

from meshcat.servers.zmqserver import ZMQWebSocketBridge

HOST = "127.0.0.1"


class LoopbackBridge(ZMQWebSocketBridge):  # type: ignore[misc]
    """meshcat's ZMQ-to-websocket bridge with its web server bound to 127.0.0.1."""

    def make_app(self) -> Any:
        """Meshcat's web application, whose ``listen`` binds the loopback address only."""
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **options: listen(port, address=HOST, **options)
        return app

    def handle_zmq(self, frames: list[bytes]) -> None:
        """Meshcat's commands, plus ``clients``: how many browsers are connected, at once."""
        if frames[0] == b"clients":
            self.zmq_socket.send(str(len(self.websocket_pool)).encode())
        else:
            super().handle_zmq(frames)


def main() -> None:
    """Start the bridge, print its URLs and serve until killed or orphaned."""
    import tornado.ioloop

    parent = os.getppid()
    bridge = LoopbackBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    def stop_if_orphaned() -> None:  # the process that started this one is gone
        if os.getppid() != parent:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(stop_if_orphaned, 1000).start()
    bridge.run()


if __name__ == "__main__":
    main()
