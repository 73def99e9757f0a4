"""meshcat's server on 127.0.0.1 only, in a background thread, with a handle to stop it.

meshcat 0.3.2's ``ZMQWebSocketBridge`` binds its ZMQ socket to 127.0.0.1 but its HTTP and
websocket server to every interface (``app.listen(port)``, i.e. 0.0.0.0 and [::]),
although it prints a 127.0.0.1 URL. :class:`ViewerServer` runs the same bridge with the
HTTP sockets bound to 127.0.0.1 (``tornado.netutil.bind_sockets(port, "127.0.0.1")``)
and the ZMQ socket on a free loopback port.

Loopback binding alone does not keep other pages out: a page the user visits can rename
its own host to 127.0.0.1 (DNS rebinding) and then read the viewer and open its websocket.
Every request must name a loopback host and this port in ``Host`` (else 403), and the
websocket also in ``Origin`` (:func:`allowed_host`, :func:`allowed_origin`); messages a
browser sends on the websocket that are not meshcat's image replies are ignored (meshcat's
own handler prints a traceback for each), and tornado's log lines are made visible
(:class:`VisibleLog`: a request path with escape sequences cannot reach the terminal).

The scene is sent before any browser connects, and meshcat's ``wait()`` request is never
sent: with meshcat 0.3.2, a ``wait()`` after a scene command makes the next command hang
(checked here). The bridge keeps the scene tree and sends all of it to each browser when
it connects, so there is nothing to wait for; :meth:`ViewerServer.wait_for_browser` (also
behind ``visualizer.wait()``) watches the connected websockets from Python instead.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import threading
import time
import webbrowser
from collections.abc import Sequence
from typing import Any

from fault_tolerance.core.printable import visible
from fault_tolerance.errors import InputError, ViewerError

#: The only interface the viewer listens on.
HOST = "127.0.0.1"
#: First port tried when none is given (meshcat's default), then the next 99.
DEFAULT_PORT = 7000
#: Seconds to wait for the server thread to start or for a reply from it.
TIMEOUT = 20.0
#: The host names a request may give in ``Host`` and ``Origin`` (with the server's port).
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
#: tornado's loggers, whose lines :class:`VisibleLog` escapes.
TORNADO_LOGGERS = ("tornado.access", "tornado.application", "tornado.general")


def allowed_host(host: str | None, port: int) -> bool:
    """True for a ``Host`` header naming a loopback name and ``port`` (DNS rebinding)."""
    value = (host or "").strip().lower()
    names = {f"{name}:{port}" for name in LOOPBACK_NAMES}
    if port == 80:
        names.update(LOOPBACK_NAMES)
    return value in names


def allowed_origin(origin: str | None, port: int) -> bool:
    """True for an ``Origin`` of this server's own page (``http://127.0.0.1:PORT``...)."""
    from urllib.parse import urlsplit

    parts = urlsplit((origin or "").strip().lower())
    return parts.scheme == "http" and parts.path in ("", "/") and allowed_host(parts.netloc,
                                                                                port)


class VisibleLog(logging.Filter):
    """Rewrites a log record's text with control characters made visible (never drops it)."""

    def filter(self, record: logging.LogRecord) -> bool:  # noqa: D102
        record.msg, record.args = visible(record.getMessage()), None
        return True


def bind_loopback(port: int | None) -> list:
    """Listening sockets on 127.0.0.1: the given port, or the first free one from 7000.

    Raises:
        InputError: the port number is out of range.
        ViewerError: the port is in use (or cannot be bound).
    """
    from tornado.netutil import bind_sockets

    if port is None:
        for candidate in range(DEFAULT_PORT, DEFAULT_PORT + 100):
            try:
                return bind_sockets(candidate, address=HOST)
            except OSError:
                continue
        return bind_sockets(0, address=HOST)
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InputError(f"port must be an integer in 0..65535 (0: any free one), got {port!r}",
                         parameter="port")
    try:
        return bind_sockets(port, address=HOST)
    except OSError as e:
        raise ViewerError(
            f"cannot serve on {HOST}:{port}: {e.strerror or e} (in use?); "
            "choose another port, or omit port to use a free one", parameter="port"
        ) from e


def _handler_classes(zmqserver: Any) -> tuple[type, type]:
    """The page and websocket handlers of meshcat, for loopback pages only (DNS rebinding)."""
    import tornado.web

    class LoopbackOnly:
        """Refuses (403) a request whose ``Host`` is not this loopback server."""

        request: Any  # tornado's RequestHandler.request, in the classes that mix this in

        def prepare(self) -> None:
            port = int(self.request.connection.stream.socket.getsockname()[1])
            if not allowed_host(self.request.headers.get("Host"), port):
                raise tornado.web.HTTPError(403)

    class QuietWebSocket(LoopbackOnly, zmqserver.WebSocketHandler):
        """meshcat's websocket handler: loopback pages only, no prints, no tracebacks."""

        def check_origin(self, origin: str) -> bool:
            port = int(self.request.connection.stream.socket.getsockname()[1])
            return allowed_origin(origin, port)

        def open(self) -> None:
            self.bridge.websocket_pool.add(self)
            self.bridge.send_scene(self)

        def on_message(self, message: Any) -> None:
            try:  # meshcat's page sends only image replies ({"data": ...})
                data = json.loads(message)["data"]
            except (ValueError, TypeError, KeyError):
                return
            with contextlib.suppress(Exception):
                self.bridge.send_image(data)

        def on_close(self) -> None:
            self.bridge.websocket_pool.discard(self)

    class LoopbackStatic(LoopbackOnly, zmqserver.StaticFileHandlerNoCache):
        """meshcat's viewer page and scripts, for loopback requests only."""

    return LoopbackStatic, QuietWebSocket


def _bridge_classes() -> tuple[type, type]:
    """The loopback bridge and its websocket handler (defined lazily: meshcat imports zmq)."""
    import tornado.httpserver
    import tornado.web
    import zmq

    from fault_tolerance.viewer.export import meshcat_server_module

    zmqserver: Any = meshcat_server_module()  # a module: its classes are subclassed here
    VIEWER_HTML, VIEWER_ROOT = zmqserver.VIEWER_HTML, zmqserver.VIEWER_ROOT
    LoopbackStatic, QuietWebSocket = _handler_classes(zmqserver)

    class LoopbackApplication(tornado.web.Application):
        """A tornado application whose listen() serves pre-bound loopback sockets."""

        sockets: Sequence[Any] = ()
        http_server: Any = None

        def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:
            server = tornado.httpserver.HTTPServer(self, **kwargs)
            server.add_sockets(self.sockets)
            self.http_server = server
            return server

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        """meshcat's ZMQ/websocket bridge listening on 127.0.0.1 only."""

        def __init__(self, sockets: list) -> None:
            self._sockets = sockets
            port = int(sockets[0].getsockname()[1])
            super().__init__(zmq_url=f"tcp://{HOST}:*", host=HOST, port=port)

        def make_app(self) -> Any:
            app = LoopbackApplication(
                [
                    (r"/static/(.*)", LoopbackStatic,
                     {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}),
                    (r"/", QuietWebSocket, {"bridge": self}),
                ],
                log_function=lambda handler: None,
            )
            app.sockets = self._sockets
            return app

        def setup_zmq(self, url: str) -> tuple:
            sock, stream, _ = super().setup_zmq(url)
            return sock, stream, sock.getsockopt_string(zmq.LAST_ENDPOINT)

    return LoopbackBridge, QuietWebSocket


def _client_window(zmq_url: str, web_url: str, wait: Any) -> Any:
    """A meshcat window connected to the bridge over ZMQ, with a reply timeout.

    ``wait()`` calls ``wait`` (no ZMQ ``wait`` request, see the module docstring).
    """
    import zmq

    from fault_tolerance.viewer.export import meshcat_server_module

    meshcat_server_module()
    from meshcat.visualizer import ViewerWindow

    class ClientWindow(ViewerWindow):
        def __init__(self) -> None:  # no server start, no URL request, no prints
            self.server_proc = None
            self.zmq_url = zmq_url
            self.web_url = web_url
            self.zmq_socket = self.context.socket(zmq.REQ)
            self.zmq_socket.setsockopt(zmq.RCVTIMEO, int(TIMEOUT * 1000))
            self.zmq_socket.setsockopt(zmq.LINGER, 0)
            self.zmq_socket.connect(zmq_url)

        def send(self, command: Any) -> None:
            try:
                super().send(command)
            except zmq.Again as e:
                raise ViewerError("the meshcat server did not answer") from e

        def wait(self) -> str:
            wait()
            return "ok"

        def close(self) -> None:
            self.zmq_socket.close(linger=0)

    return ClientWindow()


class ViewerServer:
    """A running meshcat server on 127.0.0.1 (see :func:`start_server`).

    Attributes:
        host: always ``"127.0.0.1"``.
        port: the HTTP port.
        url: the viewer page, ``http://127.0.0.1:<port>/static/``.
        zmq_url: the ZMQ endpoint of the scene commands.
        visualizer: a ``meshcat.Visualizer`` that draws into this server.
        mechanism: the mechanism shown (set by :func:`~fault_tolerance.viewer.serve`).
        marks: its highlighted joints (set by :func:`~fault_tolerance.viewer.serve`).
        info: what was drawn (set by :func:`~fault_tolerance.viewer.serve`).
    """

    def __init__(self, port: int | None = None) -> None:
        """Bind the port (raises at once when it is in use) and start the server thread."""
        self.host = HOST
        self.mechanism: Any = None
        self.marks: Any = None
        self.info: Any = None
        self._sockets = bind_loopback(port)
        self.port = int(self._sockets[0].getsockname()[1])
        self.url = f"http://{HOST}:{self.port}/static/"
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._bridge: Any = None
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="meshcat-server", daemon=True)
        self._thread.start()
        if not self._ready.wait(TIMEOUT) or self._error is not None:
            self._close_sockets()
            raise ViewerError(f"the meshcat server did not start: {self._error}") from self._error
        bridge: Any = self._bridge  # set by the server thread (_run) before _ready
        self.zmq_url = bridge.zmq_url
        from fault_tolerance.viewer.export import meshcat_server_module

        meshcat_server_module()
        import meshcat

        window = _client_window(self.zmq_url, self.url, self.wait_for_browser)
        self.visualizer = meshcat.Visualizer(window=window)

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        for name in TORNADO_LOGGERS:
            log = logging.getLogger(name)
            if not any(isinstance(f, VisibleLog) for f in log.filters):
                log.addFilter(VisibleLog())
        try:
            bridge_cls, _ = _bridge_classes()
            self._bridge = bridge_cls(self._sockets)
        except BaseException as e:  # reported to the starting thread
            self._error = e
            self._ready.set()
            loop.close()
            return
        self._ready.set()
        try:
            self._bridge.ioloop.start()
        finally:
            loop.close()

    async def _shutdown(self) -> None:
        bridge = self._bridge
        if bridge.app.http_server is not None:
            bridge.app.http_server.stop()
        for ws in list(bridge.websocket_pool):
            ws.close()
        await asyncio.sleep(0.05)
        bridge.zmq_stream.close()
        bridge.ioloop.stop()

    def _close_sockets(self) -> None:
        for s in self._sockets:
            with contextlib.suppress(OSError):
                s.close()

    @property
    def running(self) -> bool:
        """True until :meth:`close`."""
        return not self._closed and self._thread.is_alive()

    def open_browser(self) -> bool:
        """Open the viewer page in the default web browser; False when none was found."""
        try:
            return bool(webbrowser.open(self.url, new=2))
        except webbrowser.Error:
            return False

    @property
    def browsers(self) -> int:
        """How many browser pages are connected now."""
        return len(self._bridge.websocket_pool) if self.running else 0

    def wait_for_browser(self, timeout: float | None = None, poll: float = 0.1) -> bool:
        """Block until a browser page is connected; False when ``timeout`` (s) ran out."""
        end = None if timeout is None else time.monotonic() + timeout
        while self.browsers == 0:
            if not self.running or (end is not None and time.monotonic() > end):
                return False
            time.sleep(poll)
        return True

    def serve_forever(self, poll: float = 0.2) -> None:
        """Block until the server stops (Ctrl-C raises KeyboardInterrupt here)."""
        while self.running:
            time.sleep(poll)

    def close(self) -> None:
        """Stop the server, close its sockets and the client connection (idempotent)."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(Exception):
            self.visualizer.window.close()
        if self._thread.is_alive():
            self._bridge.ioloop.add_callback(self._shutdown)
            self._thread.join(TIMEOUT)
        self._close_sockets()

    def __enter__(self) -> ViewerServer:
        """Use as a context manager: closed on exit."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the server."""
        self.close()

    def __repr__(self) -> str:
        """Show the URL and whether it is running."""
        state = "running" if self.running else "closed"
        return f"<ViewerServer {self.url} ({state})>"


def start_server(port: int | None = None) -> ViewerServer:
    """Start a meshcat server on 127.0.0.1 (``port`` None: the first free port from 7000)."""
    return ViewerServer(port)
