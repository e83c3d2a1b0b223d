"""Running a study's batches on a Dask cluster (``dask.distributed``, an optional dependency).

Each pending batch is one task, ``run_batch(study, indices, threads)``; the study travels to the
workers pickled (cloudpickle: factories defined in scripts travel by value) and each worker loads
the robot by name once. Results come back as they finish and are saved by the caller, so a lost
worker or a failed batch leaves every finished batch on disk.
"""

from __future__ import annotations

import importlib.util
import re
import socket
import struct
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from ctkit.exceptions import CtkitError, InvalidParameterError
from ctkit.study._futures import collect
from ctkit.study.spec import Study
from ctkit.study.table import StudyTable

__all__ = [
    "CONNECT_TIMEOUT",
    "MissingDependencyError",
    "SchedulerConnectionError",
    "connect",
    "parse_scheduler_address",
    "probe_scheduler",
    "run_on_dask",
]

CONNECT_TIMEOUT = 5.0  # [s] to reach a scheduler (Dask's own default is 30 s)
_DEFAULT_PORT = 8786  # Dask's scheduler port
_NETWORK = ("tcp", "tls", "ws", "wss")  # schemes with a host and a port
_SCHEMES = (*_NETWORK, "inproc", "ucx")
_LENGTH = struct.Struct("Q")  # the length prefix of a frame of distributed.comm.tcp
_HANDSHAKE_MAX = 1 << 24  # [bytes] far above a handshake's few hundred
_HOST_PORT = re.compile(
    r"^(?:\[(?P<ipv6>[0-9A-Fa-f:.]+)\]|(?P<host>[^:/\[\]]+))(?::(?P<port>[^:/]*))?$"
)


class MissingDependencyError(CtkitError, ImportError):
    """An optional dependency is not installed."""


class SchedulerConnectionError(CtkitError, ConnectionError):
    """No Dask scheduler answers at an address.

    Attributes:
        address: the scheduler's address, as given.
        reason: why the connection failed (refused, unknown host, timed out, ...).
    """

    def __init__(self, address: str, reason: str) -> None:
        self.address = address
        self.reason = reason
        super().__init__(
            f"cannot reach a Dask scheduler at {address!r}: {reason}; start one there "
            "(dask scheduler), check the address, or run the study locally (no scheduler)"
        )


def parse_scheduler_address(address: Any) -> tuple[str, str, int | None]:
    """The scheme, host and port of a Dask scheduler's address.

    ``"tcp://10.0.0.5:8786"``, ``"10.0.0.5"`` (tcp and Dask's port 8786 by default),
    ``"tls://[::1]:8786"``; ``inproc://`` and ``ucx://`` addresses have no port here (``None``).

    Raises:
        InvalidParameterError: not a string, an unknown scheme, no host, or a port that is not
            an integer in 1..65535.
    """
    expected = "expected a Dask scheduler address such as 'tcp://host:8786'"
    if not isinstance(address, str) or not address.strip():
        raise InvalidParameterError("scheduler", address, expected)
    text = address.strip()
    scheme, separator, rest = text.partition("://")
    if not separator:
        scheme, rest = "tcp", text
    if scheme not in _SCHEMES:
        raise InvalidParameterError(
            "scheduler", address, f"unknown scheme {scheme!r}: one of {list(_SCHEMES)}"
        )
    if scheme not in _NETWORK:
        return scheme, rest, None
    match = _HOST_PORT.match(rest.rstrip("/"))
    if match is None:
        raise InvalidParameterError("scheduler", address, f"{expected} (no host:port in it)")
    host = match.group("ipv6") or match.group("host")
    port_text = match.group("port")
    if port_text is None:
        return scheme, host, _DEFAULT_PORT
    if not (port_text.isascii() and port_text.isdigit()) or not 1 <= int(port_text) <= 65535:
        raise InvalidParameterError(
            "scheduler", address, f"port {port_text!r} is not an integer in 1..65535"
        )
    return scheme, host, int(port_text)


def connect(scheduler: str | None, client: Any, timeout: float = CONNECT_TIMEOUT) -> Any:
    """The Dask client: ``client`` itself, or a new one connected to ``scheduler``.

    The address is parsed first (:func:`parse_scheduler_address`). For a ``tcp://`` address the
    scheduler is probed within ``timeout`` [s] before Dask connects: a plain TCP connection
    (refused at once by a closed port), then the first frame of the handshake a Dask scheduler
    sends as soon as it accepts a connection (:func:`probe_scheduler`); a server that accepts
    and stays silent, or answers with something else (an HTTP or SSH server), is refused
    there. Then the Dask client connects with the same ``timeout``.

    Raises:
        MissingDependencyError: ``dask.distributed`` is not installed.
        InvalidParameterError: ``scheduler`` is not a valid address, or ``timeout`` is not a
            positive number of seconds.
        SchedulerConnectionError: no Dask scheduler answers there within ``timeout``, or Dask
            refuses the address (an ``inproc://`` address of no scheduler in this process, a
            scheme whose transport is not installed).
    """
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise MissingDependencyError(
            "running a study on Dask needs dask.distributed: pip install 'ctkit[dask]' "
            "(or run it locally: leave scheduler and client unset)"
        ) from exc
    if client is not None:
        return client
    if (
        isinstance(timeout, bool)
        or not isinstance(timeout, (int, float))
        or not 0 < timeout < float("inf")
    ):
        raise InvalidParameterError(
            "connect_timeout", timeout, "must be a positive, finite number of seconds"
        )
    scheme, host, port = parse_scheduler_address(scheduler)
    address = str(scheduler).strip()
    if port is not None:
        address = f"{scheme}://{f'[{host}]' if ':' in host else host}:{port}"
        if scheme == "tcp":
            probe_scheduler(host, port, timeout, address)
        else:  # tls, ws, wss: the client speaks first; the TCP connection at least
            try:
                with socket.create_connection((host, port), timeout=timeout):
                    pass
            except OSError as exc:
                raise SchedulerConnectionError(address, _reason(exc, timeout)) from None
    else:
        _check_local_transport(scheme, host, address)
    try:
        return Client(address, timeout=timeout)  # type: ignore[no-untyped-call]
    except Exception as exc:  # OSError, TimeoutError, ValueError (inproc), ImportError (ucx)...
        raise SchedulerConnectionError(address, _reason(exc, timeout)) from exc


def probe_scheduler(host: str, port: int, timeout: float, address: str | None = None) -> None:
    """Check that a Dask scheduler listens at ``host:port`` (TCP), within ``timeout`` [s].

    A Dask scheduler writes its handshake as soon as it accepts a connection: a frame whose
    first 8 bytes are its length (an unsigned 64-bit integer, native byte order, as
    ``distributed.comm.tcp`` writes it; a handshake is a few hundred bytes). The probe connects,
    reads those 8 bytes and closes; Dask's own client would wait forever for a handshake that
    never comes, or allocate what the first bytes of an HTTP answer read as a length.

    Raises:
        SchedulerConnectionError: the connection is refused, nothing comes within ``timeout``,
            the connection is closed, or the first bytes are no Dask frame length.
    """
    where = address if address is not None else f"tcp://{host}:{port}"
    deadline = time.monotonic() + timeout
    try:
        with socket.create_connection((host, port), timeout=timeout) as connection:
            received = b""
            while len(received) < _LENGTH.size:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError
                connection.settimeout(left)
                chunk = connection.recv(_LENGTH.size - len(received))
                if not chunk:
                    raise SchedulerConnectionError(
                        where,
                        "the server closed the connection without a Dask handshake (not a Dask "
                        "scheduler?)",
                    )
                received += chunk
    except SchedulerConnectionError:
        raise
    except TimeoutError:
        raise SchedulerConnectionError(
            where,
            f"a server accepts connections there but sent no Dask handshake within {timeout:g} "
            "s (not a Dask scheduler, or one that hangs; raise connect_timeout for a slow link)",
        ) from None
    except OSError as exc:
        raise SchedulerConnectionError(where, _reason(exc, timeout)) from None
    (length,) = _LENGTH.unpack(received)
    if not 0 < length <= _HANDSHAKE_MAX:
        raise SchedulerConnectionError(
            where,
            f"the server's first bytes {received!r} are no Dask handshake (an HTTP, SSH or other "
            "server listens on that port)",
        )


def _check_local_transport(scheme: str, location: str, address: str) -> None:
    """Refuse an ``inproc://`` address no scheduler of this process has, or an absent ``ucx``.

    Dask's own client would raise a raw ``ValueError``, ``OSError`` or ``TypeError`` there, and
    leave a half-built client that blocks for seconds when it is collected.
    """
    if scheme == "inproc":
        from distributed.comm.inproc import global_manager

        try:
            listener = global_manager.get_listener_for(location)  # type: ignore[no-untyped-call]
        except Exception as exc:  # ValueError: not ip/pid/n, or another process's pid
            raise SchedulerConnectionError(
                address,
                f"not an in-process address of this process ({type(exc).__name__}: {exc}); "
                "inproc:// reaches only a scheduler started in the same process, use its "
                "scheduler.address",
            ) from None
        if listener is None:
            raise SchedulerConnectionError(
                address,
                "no scheduler of this process listens at this in-process address (inproc:// "
                "reaches only a scheduler started in the same process)",
            )
    elif scheme == "ucx" and importlib.util.find_spec("distributed_ucxx") is None:
        raise SchedulerConnectionError(
            address, "the UCX transport is not installed (pip install distributed-ucxx)"
        )


def _reason(exc: BaseException, timeout: float) -> str:
    """Why a connection failed, in words."""
    if isinstance(exc, ConnectionRefusedError):
        return "connection refused (nothing listens on that port)"
    if isinstance(exc, socket.gaierror):
        return f"unknown host ({exc})"
    if isinstance(exc, TimeoutError):
        return f"no answer within {timeout:g} s"
    return f"{type(exc).__name__}: {exc}"


def run_on_dask(
    client: Any,
    study: Study,
    pending: Sequence[tuple[int, list[int]]],
    finished: Callable[[int, StudyTable], None],
    threads: int,
) -> None:
    """Submit every pending batch and hand each result to ``finished`` as it arrives.

    On a failure the batches not yet started are cancelled, those running are waited for and
    handed to ``finished`` as they complete, and then the first failure is raised.
    """
    from dask.distributed import as_completed

    from ctkit.study.runner import run_batch

    futures = {
        client.submit(run_batch, study, batch, threads, pure=False): index
        for index, batch in pending
    }
    collect(
        futures,
        as_completed(futures),  # type: ignore[no-untyped-call]
        finished,
        lambda: _cancel_queued(client, futures),
    )


def _cancel_queued(client: Any, futures: Iterable[Any]) -> None:
    """Cancel the futures whose tasks no worker is processing yet."""
    running = {key for keys in client.processing().values() for key in keys}
    for future in futures:
        if not future.done() and future.key not in running:
            future.cancel()
