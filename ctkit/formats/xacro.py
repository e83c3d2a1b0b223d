"""xacro: expanded to URDF by the ``xacro`` package from PyPI, without ROS.

``$(find pkg)`` (and ``${find('pkg')}``) would ask ROS's package index; here it is resolved
through the package directories the caller gives: the first ``DIR/pkg``. ``package://pkg/...``
paths in the expanded URDF (meshes) are looked up the same way by :func:`find_package`, as
Pinocchio does when it loads the geometry.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

from ctkit.exceptions import RobotLoadError

__all__ = ["expand_xacro", "find_package", "unresolved_packages"]

_LOCK = threading.Lock()
_PACKAGE_URI = re.compile(r"package://([^/\"'\s]+)")


class _UnresolvedPackageError(Exception):
    def __init__(self, package: str) -> None:
        self.package = package
        super().__init__(package)


def _unresolved_in(error: BaseException | None) -> _UnresolvedPackageError | None:
    """The unresolved package behind ``error`` (xacro wraps the exceptions it meets)."""
    seen = 0
    while error is not None and seen < 10:
        if isinstance(error, _UnresolvedPackageError):
            return error
        error = getattr(error, "exc", None) or error.__cause__ or error.__context__
        seen += 1
    return None


def find_package(package: str, package_dirs: Sequence[str]) -> Path | None:
    """The folder of ``package``: the first ``DIR/package`` (as Pinocchio resolves them)."""
    for folder in package_dirs:
        candidate = Path(folder) / package
        if candidate.is_dir():
            return candidate
    return None


def unresolved_packages(urdf_xml: str, package_dirs: Sequence[str]) -> list[str]:
    """The packages named in ``package://`` paths of ``urdf_xml`` that no directory holds."""
    names = sorted(set(_PACKAGE_URI.findall(urdf_xml)))
    return [name for name in names if find_package(name, package_dirs) is None]


@contextlib.contextmanager
def _find_through(package_dirs: Sequence[str]) -> Iterator[None]:
    """Make xacro's ``find`` look in ``package_dirs`` (xacro keeps it in module globals)."""
    import xacro.substitution_args as substitution

    def find(package: str) -> str:
        folder = find_package(package, package_dirs)
        if folder is None:
            raise _UnresolvedPackageError(package)
        return str(folder)

    saved_function = substitution._eval_find
    saved_symbol = substitution._eval_dict["find"]
    with _LOCK:
        substitution._eval_find = find
        substitution._eval_dict["find"] = find
        try:
            yield
        finally:
            substitution._eval_find = saved_function
            substitution._eval_dict["find"] = saved_symbol


def expand_xacro(
    path: str | os.PathLike[str],
    arguments: Mapping[str, object] | None = None,
    package_dirs: Sequence[str] = (),
) -> tuple[str, list[str]]:
    """Expand a xacro file into URDF text.

    Args:
        path: the ``.xacro`` file.
        arguments: values of its ``<xacro:arg>`` arguments (converted with ``str``).
        package_dirs: folders searched for ``$(find pkg)``.

    Returns:
        The URDF document, and what xacro printed (warnings), one line each.

    Raises:
        RobotLoadError: a package is not found (the message names it and the folders searched),
            an argument is missing, or xacro refuses the file (its own message).
    """
    import xacro

    source = os.fspath(path)
    mappings = {str(k): str(v) for k, v in (arguments or {}).items()}
    printed = io.StringIO()
    try:
        with _find_through(package_dirs), contextlib.redirect_stderr(printed):
            document = xacro.process_file(source, mappings=mappings)
            text = str(document.toprettyxml(indent="  "))
    except Exception as exc:  # xacro raises its own exceptions, NameError, XML errors, ...
        missing = _unresolved_in(exc)
        if missing is None:
            detail = str(exc) or type(exc).__name__
            if type(exc).__name__ == "ArgException":
                detail = (
                    f"the argument {detail} is not set: give it, e.g. "
                    f"xacro_args={{{detail!r}: ...}} or --xacro-arg {detail}=..."
                )
            lines = printed.getvalue().splitlines()
            extra = " ".join(line.strip() for line in lines if line.strip())
            raise RobotLoadError(source, f"xacro: {detail}. {extra}".strip()) from None
        searched = ", ".join(package_dirs) or "none given"
        raise RobotLoadError(
            source,
            f"xacro: package {missing.package!r} ($(find {missing.package})) is not in any "
            f"package directory (searched: {searched}); pass the folder that holds it: "
            "package_dirs=[...] or --package-dir",
        ) from None
    messages = [
        f"xacro: {line.strip()}" for line in printed.getvalue().splitlines() if line.strip()
    ]
    return text, messages
