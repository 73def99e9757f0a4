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
  recomputes its tasks). Every worker it sees must import this version of fault_tolerance
  (:func:`check_imports`, run again whenever the number of workers changes); a worker that
  cannot is an error naming the cause, before any task is sent to it where possible.

The timeouts are module constants, read at call time (tests patch them).
"""

from __future__ import annotations

import asyncio
import socket
import time
from collections.abc import Callable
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


class WorkerImportError(EngineError):
    """The Dask workers cannot import fault_tolerance, or run another version of it."""


def worker_import_error(address: str, reason: str) -> WorkerImportError:
    """``the Dask workers at ADDRESS cannot import fault_tolerance: REASON; install it ...``."""
    from fault_tolerance import _version

    return WorkerImportError(
        f"the Dask workers at {address} cannot import fault_tolerance: {reason}; install it "
        f"in the workers' environment (fault-tolerance {_version.__version__}, the version "
        "of this process, on every worker host)")


def _import_probe() -> Callable[[], tuple[bool, str]]:
    """The function :func:`check_imports` runs on every worker.

    It returns (True, the version) or (False, the import's error). It is nested, so that
    it is pickled by value: it runs on a worker that cannot import this module.
    """
    def probe() -> tuple[bool, str]:
        try:
            from fault_tolerance import _version  # the package's __init__ first
        except Exception as e:
            return False, f"{type(e).__name__}: {e}"
        return True, str(_version.__version__)

    return probe


def check_imports(client: Any, address: str) -> int:
    """Check that every worker attached imports fault_tolerance, of this version.

    A worker that cannot import it fails to read the tasks and warm-up plugin sent to it
    (it closes its connection and exits), which otherwise looks like a lost worker.
    ``client.run`` sends :func:`_import_probe`'s function, which runs there anyway.

    A worker whose connection fails during the check (an ``OSError``, such as distributed's
    ``CommClosedError``: killed, or leaving) is not counted, so :class:`Watch` checks again
    when the set of workers next changes; it is not an import failure (before, a worker
    killed as the check ran was reported as one).

    Returns:
        The number of workers that answered (0 while none is attached, or the scheduler is
        going away: :class:`Watch` says so).

    Raises:
        WorkerImportError: a worker cannot import fault_tolerance or has another version.
    """
    from fault_tolerance import _version

    version = _version.__version__
    try:
        answers = client.run(_import_probe(), on_error="return")
    except Exception:  # the scheduler going away
        return 0
    answered = 0
    for worker, answer in sorted(answers.items()):
        if isinstance(answer, OSError):  # the worker went away while it was asked
            continue
        answered += 1
        ok, text = answer if isinstance(answer, tuple) else (False, f"{answer!r}")
        if not ok:
            raise worker_import_error(address, f"{text} (worker {worker})")
        if text != version:
            raise worker_import_error(address, f"worker {worker} has version {text}, this "
                                      f"process {version}")
    return answered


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
        self.checked = 0  # the number of workers at the last import check (0: none yet)

    def check(self) -> None:
        """Raise if the scheduler is gone, a worker lacks the package, or none is attached.

        No worker attached is an error after :data:`NO_WORKER_TIMEOUT` s.

        Raises:
            EngineError: the scheduler was lost, or no worker for :data:`NO_WORKER_TIMEOUT`.
            WorkerImportError: a worker cannot import fault_tolerance (:func:`check_imports`,
                whenever the number of workers has changed).
        """
        if self.client.status not in ("running", "connecting"):
            raise lost_scheduler(self.address)
        now = time.monotonic()
        workers, threads = self._workers() if self.client.status == "running" else (0, 0)
        if threads > 0:
            self.last_worker = now
            if workers != self.checked:
                self.checked = check_imports(self.client, self.address)
        elif now - self.last_worker > float(NO_WORKER_TIMEOUT):
            raise EngineError(
                f"no Dask worker has been attached to the scheduler at {self.address} for "
                f"{NO_WORKER_TIMEOUT:g} s (all lost, or none started); start one with "
                f"'dask worker {self.address}'")
        else:
            self.checked = 0

    def ready(self, passed: Callable[[], bool] = lambda: False) -> None:
        """Wait (bounded as :meth:`check`) for a worker, and check the workers' imports.

        ``passed()`` True (the run's deadline) ends the wait early.

        Raises:
            EngineError: as :meth:`check`.
        """
        self.check()
        while (not self.checked and not passed() and self.client.status == "running"
               and self._workers()[1] == 0):
            time.sleep(float(POLL))
            self.check()

    def _workers(self) -> tuple[int, int]:
        """(workers, threads) attached to the scheduler."""
        try:
            info = self.client.scheduler_info(n_workers=0)
            return int(info.get("n_workers", 0)), int(info.get("total_threads", 0))
        except Exception:  # the scheduler is going away: the status says so next time
            return 0, 0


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
    "WorkerImportError",
    "cannot_connect",
    "check_address",
    "check_imports",
    "lost_scheduler",
    "probe",
    "worker_import_error",
]
