"""An in-memory meshcat window: it records the scene commands instead of sending them to a server.

meshcat's ``static_html()`` replays the server's scene tree into a page; the same commands can be
kept here, in the order they were sent, so an export needs no server, no port and no subprocess.
"""

from __future__ import annotations

import base64
from typing import Any

__all__ = ["SceneRecorder"]


class SceneRecorder:
    """Stands in for ``meshcat.visualizer.ViewerWindow``: ``send`` keeps each command.

    Attributes:
        commands: the lowered commands (plain dicts, as meshcat sends them), in order.
    """

    def __init__(self) -> None:
        self.commands: list[dict[str, Any]] = []

    def send(self, command: Any) -> None:
        """Record a meshcat command (anything with a ``lower()`` method)."""
        self.commands.append(command.lower())

    def visualizer(self) -> Any:
        """A ``meshcat.Visualizer`` whose commands come to this recorder."""
        import meshcat

        return meshcat.Visualizer(window=self)

    def packed(self) -> list[str]:
        """The commands msgpack-encoded and base64-encoded, as a meshcat page decodes them."""
        import umsgpack

        return [base64.b64encode(umsgpack.packb(cmd)).decode("ascii") for cmd in self.commands]
