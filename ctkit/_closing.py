"""`Closing`: the context-manager protocol of objects that hold a resource until ``close()``."""

from __future__ import annotations

from types import TracebackType
from typing import TypeVar

_Self = TypeVar("_Self", bound="Closing")


class Closing:
    """``with Thing(...) as thing:`` calls ``thing.close()`` on the way out, errors or not."""

    def close(self) -> None:
        """Release the resource (subclasses override it)."""
        raise NotImplementedError

    def __enter__(self: _Self) -> _Self:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
