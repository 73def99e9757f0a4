"""Reaching a Dask cluster with bounded waits: the address, the handshake, the watch.

Every wait on a cluster has a bound and a sentence for when it runs out:

* :func:`check_address`: the scheme is one this installation can speak (``tls://`` needs
  certificates in the Dask configuration, ``ucx://`` the ``distributed-ucxx`` package).
* :func:`probe`: something listens at the address (a refused connection is said at once)
  and answers Dask's handshake and an ``identity`` request as a *scheduler* within
  :data:`PROBE_TIMEOUT` seconds. An HTTP server (the scheduler's dashboard port, say) never
  sends Dask's handshake, and a service that sends anything else is not read as Dask
  frames (whose garbage length prefixes ran the client out of memory).
* :class:`Watch`: while a run waits for results, the scheduler must stay connected and keep
  at least one worker; none for :data:`NO_WORKER_TIMEOUT` seconds is an error naming the
  address (a lost worker with others left, or one that comes back, changes nothing: Dask
  recomputes its tasks).

The timeouts are module constants, read at call time (tests patch them).
"""

from __future__ import annotations

import asyncio
import socket
import time
from typing import Any

from fault_tolerance.errors import FaultToleranceError

#: Seconds for an address to accept a connection and answer Dask's handshake.
PROBE_TIMEOUT = 5.0
#: Seconds a run waits with no worker attached to the scheduler before it fails.
NO_WORKER_TIMEOUT = 60.0
#: Seconds between two looks at the cluster while no result arrives.
POLL = 0.5
#: Address schemes a command line may name (``inproc://`` exists inside one process only).
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")


class EngineError(FaultToleranceError):
    """The Dask backend could not start, connect or finish (for example, a bad address)."""


def _start_hint(address: str) -> str:
    return f"start one with 'dask scheduler' and 'dask worker {address}'"


def cannot_connect(address: str, reason: str) -> EngineError:
    """``could not connect to the Dask scheduler at ADDRESS: REASON``."""
    return EngineError(f"could not connect to the Dask scheduler at {address!r}: {reason}")


def check_address(address: str) -> Any:
    """The :class:`distributed.security.Security` to reach ``address`` with.

    Raises:
        EngineError: an unknown scheme, ``tls://`` without certificates, ``ucx://`` without
            its package.
    """
    from distributed.security import Security

    scheme = address.split("://", 1)[0].lower() if "://" in address else ""
    if scheme not in SCHEMES:
        raise EngineError(f"the scheduler address {address!r} needs one of the schemes "
                          f"{', '.join(s + '://' for s in SCHEMES)} (e.g. tcp://HOST:8786)")
    if scheme == "ucx":
        try:
            import distributed_ucxx  # noqa: F401
        except ImportError:
            raise EngineError(
                f"{address!r}: ucx:// needs the UCX communication backend, which is not "
                "installed: pip install distributed-ucxx (and UCX on the machine), or use "
                "tcp://") from None
    try:
        security = Security()
    except Exception as e:  # a configured certificate file that cannot be read
        raise EngineError(f"{address!r}: the Dask TLS configuration cannot be used: {e}") from e
    # Security sets its tls_* attributes from the configuration (not declared in its class)
    certificates = (getattr(security, "tls_ca_file", None),
                    getattr(security, "tls_client_cert", None))
    if scheme in ("tls", "wss") and not all(certificates):
        raise EngineError(
            f"{address!r}: {scheme}:// needs certificates and none are configured: set "
            "distributed.comm.tls.ca-file, distributed.comm.tls.client.cert and "
            "distributed.comm.tls.client.key in the Dask configuration (or the variables "
            "DASK_DISTRIBUTED__COMM__TLS__CA_FILE, ..._CLIENT__CERT, ..._CLIENT__KEY), or "
            "use tcp://")
    return security


def _host_port(address: str) -> tuple[str, int] | None:
    from distributed.comm import parse_address, parse_host_port

    scheme, location = parse_address(address)
    if scheme not in ("tcp", "tls"):
        return None
    try:
        host, port = parse_host_port(location)
    except ValueError as e:
        raise EngineError(f"{address!r} needs a port, e.g. tcp://HOST:8786") from e
    if not 0 < int(port) < 65536:  # the socket layer would wrap it (99999 tried 34463)
        raise EngineError(f"{address!r}: port {port} is not a TCP port (1-65535), e.g. "
                          "tcp://HOST:8786")
    return host, int(port)


def _listening(address: str, timeout: float) -> None:
    """Raise at once when nothing accepts a TCP connection at ``address``."""
    where = _host_port(address)
    if where is None:
        return
    try:
        socket.create_connection(where, timeout=timeout).close()
    except socket.gaierror as e:
        raise cannot_connect(address, f"cannot resolve its host ({e.strerror or e})") from e
    except ConnectionRefusedError as e:
        raise cannot_connect(address, "nothing is listening there (connection refused); "
                             + _start_hint(address)) from e
    except (TimeoutError, socket.timeout) as e:
        raise cannot_connect(address, f"no answer within {timeout:g} s (a firewall, or no "
                             "such host)") from e
    except OSError as e:
        raise cannot_connect(address, f"{e.strerror or e}") from e


async def _identity(address: str, security: Any, timeout: float) -> Any:
    from distributed.comm import connect

    comm = await connect(address, timeout=timeout,
                         **security.get_connection_args("client"))
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def probe(address: str, security: Any) -> None:
    """Check that a Dask scheduler answers at ``address`` (within :data:`PROBE_TIMEOUT` s).

    Raises:
        EngineError: nothing listens there, or what answers is not a Dask scheduler.
    """
    timeout = float(PROBE_TIMEOUT)
    _listening(address, timeout)
    try:
        reply = asyncio.run(asyncio.wait_for(_identity(address, security, timeout), timeout))
    except (asyncio.TimeoutError, TimeoutError) as e:
        raise cannot_connect(address, (
            f"it is not a Dask scheduler: it accepted the connection but did not answer "
            f"Dask's handshake within {timeout:g} s (the dashboard's port, 8787 by default, "
            "instead of the scheduler's, 8786?)")) from e
    except MemoryError as e:  # a non-Dask reply read as a frame length
        raise cannot_connect(address, "it is not a Dask scheduler (its reply is not "
                             "Dask's protocol)") from e
    except OSError as e:  # closed during the handshake
        raise cannot_connect(address, "it is not a Dask scheduler (it closed the connection "
                             f"during Dask's handshake: {e})") from e
    except Exception as e:  # whatever a foreign reply decodes to
        raise cannot_connect(address, "it is not a Dask scheduler (its reply is not Dask's "
                             f"protocol: {type(e).__name__})") from e
    kind = reply.get("type") if isinstance(reply, dict) else None
    if kind != "Scheduler":
        raise cannot_connect(address, f"it is a Dask {kind or 'service'}, not a scheduler; "
                             "give the scheduler's address")


class Watch:
    """The cluster's health while a run waits for results (see the module docstring)."""

    def __init__(self, client: Any, address: str):
        self.client = client
        self.address = address
        self.last_worker = time.monotonic()

    def check(self) -> None:
        """Raise if the scheduler is gone or no worker has been attached for too long.

        Raises:
            EngineError: the scheduler was lost, or no worker for :data:`NO_WORKER_TIMEOUT`.
        """
        if self.client.status not in ("running", "connecting"):
            raise lost_scheduler(self.address)
        now = time.monotonic()
        if self.client.status == "running" and self._threads() > 0:
            self.last_worker = now
        elif now - self.last_worker > float(NO_WORKER_TIMEOUT):
            raise EngineError(
                f"no Dask worker has been attached to the scheduler at {self.address} for "
                f"{NO_WORKER_TIMEOUT:g} s (all lost, or none started); start one with "
                f"'dask worker {self.address}'")

    def _threads(self) -> int:
        try:
            return int(self.client.scheduler_info(n_workers=0).get("total_threads", 0))
        except Exception:  # the scheduler is going away: the status says so next time
            return 0


def lost_scheduler(address: str) -> EngineError:
    """The error of a run whose scheduler went away (killed, or the network)."""
    return EngineError(f"lost the connection to the Dask scheduler at {address} before "
                       "the run finished (was the scheduler stopped?)")


__all__ = [
    "NO_WORKER_TIMEOUT",
    "POLL",
    "PROBE_TIMEOUT",
    "SCHEMES",
    "EngineError",
    "Watch",
    "cannot_connect",
    "check_address",
    "lost_scheduler",
    "probe",
]
