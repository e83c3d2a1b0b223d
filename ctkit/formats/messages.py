"""What the C++ parsers print: captured from file descriptor 2 so that it reaches the user.

Pinocchio's and urdfdom's parsers write their reasons (a missing limit, a number they could not
read) to the process's C-level stderr, where Python's ``sys.stderr`` redirection cannot see them.
:func:`captured_stderr` captures that file descriptor; the loaders turn what it caught into the
error's reason or into :class:`~ctkit.exceptions.RobotLoadWarning` warnings, so no message is lost.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator

__all__ = ["CapturedText", "captured_stderr"]


class CapturedText:
    """What a :func:`captured_stderr` block caught.

    Attributes:
        text: the captured text, set when the block exits (empty inside it).
    """

    def __init__(self) -> None:
        self.text = ""

    @property
    def lines(self) -> list[str]:
        """The captured messages, one per entry.

        Non-empty lines, stripped; urdfdom's ``at line N in FILE`` continuation is joined to the
        message it locates.
        """
        messages: list[str] = []
        for line in (raw.strip() for raw in self.text.splitlines()):
            if not line:
                continue
            if messages and line.startswith("at line "):
                messages[-1] = f"{messages[-1]} ({line})"
            else:
                messages.append(line)
        return messages


@contextlib.contextmanager
def captured_stderr() -> Iterator[CapturedText]:
    """Capture what native code writes to file descriptor 2 inside the block.

    The text is available as ``captured.text`` (and ``captured.lines``) after the block, also
    when the block raised: the caller decides where it goes (an error's reason, warnings).
    File descriptor 2 belongs to the process: what another thread writes to it meanwhile is
    captured too (and so reported with the parser's messages).
    """
    captured = CapturedText()
    sys.stderr.flush()
    with tempfile.TemporaryFile(mode="w+b") as sink:
        saved = os.dup(2)
        try:
            os.dup2(sink.fileno(), 2)
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            captured.text = sink.read().decode(errors="replace")
