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

__all__ = ["declared_arguments", "expand_xacro", "find_package", "unresolved_packages"]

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
    """Make xacro's ``find`` look in ``package_dirs``; the caller holds :data:`_LOCK`.

    xacro 2 resolves ``$(find pkg)`` and ``${find('pkg')}`` through
    ``xacro.substitution_args._eval_find``, which imports ``ament_index_python`` (ROS 2): there
    is no public hook. The function is swapped while the file is expanded and restored after.
    Every xacro run keeps its state in module globals (the file and macro stacks, the includes,
    the arguments), so the whole expansion, this swap included, runs under one lock: the
    saved value is read and restored inside it (two threads can no longer save each other's
    replacement and leave it installed).
    """
    import xacro.substitution_args as substitution

    def find(package: str) -> str:
        folder = find_package(package, package_dirs)
        if folder is None:
            raise _UnresolvedPackageError(package)
        return str(folder)

    saved_function = substitution._eval_find
    saved_symbol = substitution._eval_dict["find"]
    substitution._eval_find = find
    substitution._eval_dict["find"] = find
    try:
        yield
    finally:
        substitution._eval_find = saved_function
        substitution._eval_dict["find"] = saved_symbol


_ARG_DECLARATION = re.compile(r"<\s*xacro:arg\b[^>]*?\bname\s*=\s*[\"']([^\"']+)[\"']")
_ARG_USE = re.compile(r"\$\(\s*arg\s+([^\s)]+)\s*\)|xacro\.arg\(\s*[\"']([^\"']+)[\"']")
_UNPREFIXED = re.compile(
    r"<\s*(property|macro|include|arg)\b[^>]*?\bname\s*=\s*[\"']([^\"']+)[\"']"
)
_UNDEFINED_NAME = re.compile(r"name '([^']+)' is not defined")


def declared_arguments(texts: Sequence[str]) -> list[str]:
    """The xacro arguments files declare (``<xacro:arg name=...>``) or use (``$(arg name)``)."""
    names: dict[str, None] = {}
    for text in texts:
        names.update(dict.fromkeys(_ARG_DECLARATION.findall(text)))
        names.update(dict.fromkeys(a or b for a, b in _ARG_USE.findall(text)))
    return list(names)


def _read(files: Sequence[str]) -> dict[str, str]:
    texts = {}
    for file in dict.fromkeys(files):
        with contextlib.suppress(OSError):
            texts[file] = Path(file).read_text(encoding="utf-8", errors="replace")
    return texts


def _likely_cause(detail: str, texts: dict[str, str]) -> str:
    """The likely cause of a xacro failure, from the files read so far (empty if unknown)."""
    undefined = _UNDEFINED_NAME.search(detail)
    if undefined is None:
        return ""
    name = undefined.group(1)
    for file, text in texts.items():
        for match in _UNPREFIXED.finditer(text):
            if match.group(2) == name:
                tag = match.group(1)
                line = text.count("\n", 0, match.start()) + 1
                return (
                    f"likely cause: {file} line {line} defines <{tag} name={name!r}> without "
                    f"the xacro: prefix (ROS 1 xacro style), which xacro 2 ignores; write "
                    f"<xacro:{tag} name={name!r} .../>"
                )
    if name in declared_arguments(list(texts.values())):
        return (
            f"likely cause: {name!r} is a xacro argument, not a property: write $(arg {name}) "
            f'(or define <xacro:property name={name!r} value="$(arg {name})"/>)'
        )
    return (
        f"likely cause: no <xacro:property name={name!r}> is defined before it is used in "
        f"{', '.join(texts) or 'the file'}: define it, or check its spelling"
    )


def expand_xacro(
    path: str | os.PathLike[str],
    arguments: Mapping[str, object] | None = None,
    package_dirs: Sequence[str] = (),
) -> tuple[str, list[str]]:
    """Expand a xacro file into URDF text.

    Thread-safe: xacro keeps its state in module globals, so expansions run one at a time.

    Args:
        path: the ``.xacro`` file.
        arguments: values of its ``<xacro:arg>`` arguments (converted with ``str``); each must
            be an argument the file or its includes declare (``<xacro:arg name=...>``) or use
            (``$(arg name)``).
        package_dirs: folders searched for ``$(find pkg)``.

    Returns:
        The URDF document, and what xacro printed (warnings), one line each.

    Raises:
        RobotLoadError: a package is not found (the message names it and the folders searched),
            an argument is missing or is not one the file declares (the message lists those it
            declares), or xacro refuses the file (its message, the file, the expression and the
            likely cause, such as a ROS 1 ``<property>`` without the ``xacro:`` prefix).
    """
    import xacro

    source = os.fspath(path)
    mappings = {str(k): str(v) for k, v in (arguments or {}).items()}
    printed = io.StringIO()
    with _LOCK:
        try:
            with _find_through(package_dirs), contextlib.redirect_stderr(printed):
                document = xacro.process_file(source, mappings=mappings)
                text = str(document.toprettyxml(indent="  "))
            failure: BaseException | None = None
        except Exception as exc:  # xacro raises its own exceptions, NameError, XML errors, ...
            failure = exc
        files = [source, *(str(f) for f in xacro.all_includes)]
        stack = [str(f) for f in (xacro.filestack or []) if f]
    if failure is not None:
        failing = stack[-1] if stack else source
        raise _expansion_error(source, failure, printed.getvalue(), [*files, failing], package_dirs)
    declared = declared_arguments(list(_read(files).values()))
    unknown = [name for name in mappings if name not in declared]
    if unknown:
        raise RobotLoadError(
            source,
            f"xacro_args {unknown} {'is' if len(unknown) == 1 else 'are'} not an argument of "
            f"the file: it declares {declared or 'no argument'} (<xacro:arg name=...> or "
            "$(arg ...) in the file and its includes); check the spelling",
        )
    messages = [
        f"xacro: {line.strip()}" for line in printed.getvalue().splitlines() if line.strip()
    ]
    return text, messages


def _expansion_error(
    source: str,
    failure: BaseException,
    printed: str,
    files: Sequence[str],
    package_dirs: Sequence[str],
) -> RobotLoadError:
    """The :class:`RobotLoadError` of a failed xacro expansion: file, expression, cause."""
    missing = _unresolved_in(failure)
    if missing is not None:
        searched = ", ".join(package_dirs) or "none given"
        return RobotLoadError(
            source,
            f"xacro: package {missing.package!r} ($(find {missing.package})) is not in any "
            f"package directory (searched: {searched}); pass the folder that holds it: "
            "package_dirs=[...] or --package-dir",
        )
    detail = " ".join((str(failure) or type(failure).__name__).split())
    if type(failure).__name__ == "ArgException":
        detail = (
            f"the argument {detail} is not set: give it, e.g. "
            f"xacro_args={{{detail!r}: ...}} or --xacro-arg {detail}=..."
        )
    extra = " ".join(line.strip() for line in printed.splitlines() if line.strip())
    failing = files[-1] if len(files) > 1 else source
    cause = _likely_cause(detail, _read(files))
    where = f" (in {failing})" if failing != source else ""
    reason = f"xacro: {detail}{where}. {extra} {cause}".strip()
    return RobotLoadError(source, " ".join(reason.split()))
