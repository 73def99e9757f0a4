"""The live viewer's server is for this machine's own pages only (issue 27, class 8).

It bound 127.0.0.1, but any page the user visited could reach it by DNS rebinding: GET
/static/ was served for any ``Host``, a websocket with ``Origin`` and ``Host`` both
attacker.example was accepted and sent the whole scene, 2,000 garbage websocket frames
printed tracebacks, and a request path's escape sequences reached the terminal.
"""

from __future__ import annotations

import asyncio
import logging
import socket

import pytest

import fault_tolerance as ft
from fault_tolerance.viewer.server import allowed_host, allowed_origin

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def server():
    srv = ft.viewer.serve("table2-7r", failed=["joint3"], port=0)
    yield srv
    srv.close()


def status(port: int, host: str, path: str = "/static/") -> int:
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n".encode())
        return int(s.recv(64).split()[1])


def test_only_loopback_host_names_are_served(server):
    port = server.port
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"LOCALHOST:{port}"):
        assert status(port, host) == 200, host
    for host in ("attacker.example", f"attacker.example:{port}", "127.0.0.1",
                 f"127.0.0.1:{port + 1}", f"127.0.0.1.attacker.example:{port}"):
        assert status(port, host) == 403, host


def websocket(port: int, host: str, origin: str | None, frames: int = 0):
    import tornado.httpclient
    import tornado.websocket

    async def run():
        headers = {"Host": host, **({"Origin": origin} if origin else {})}
        request = tornado.httpclient.HTTPRequest(f"ws://127.0.0.1:{port}/", headers=headers)
        try:
            ws = await tornado.websocket.websocket_connect(request)
        except tornado.httpclient.HTTPClientError as e:
            return e.code, 0
        first = await asyncio.wait_for(ws.read_message(), 10)
        for k in range(frames):  # binary and text frames that are not meshcat's replies
            garbage = b"\x00\xffnot json" if k % 2 else "{broken"
            await ws.write_message(garbage, binary=isinstance(garbage, bytes))
        await asyncio.sleep(0.2)
        ws.close()
        return 101, len(first or b"")

    return asyncio.run(run())


def test_the_websocket_takes_its_own_page_only(server, capfd):
    port = server.port
    # the rebinding attack: Host and Origin both the attacker's (before: accepted, scene sent)
    assert websocket(port, "attacker.example", "http://attacker.example") == (403, 0)
    assert websocket(port, f"127.0.0.1:{port}", "http://attacker.example") == (403, 0)
    assert websocket(port, f"127.0.0.1:{port}", f"http://127.0.0.1:{port}.evil") == (403, 0)
    code, size = websocket(port, f"127.0.0.1:{port}", f"http://127.0.0.1:{port}", frames=2000)
    assert code == 101 and size > 0  # the page's own websocket gets the scene
    assert capfd.readouterr().err == ""  # 2,000 garbage frames: no traceback
    assert server.running


def test_log_lines_show_escape_sequences_as_text(server, caplog):
    for name in ("tornado.access", "tornado.application", "tornado.general"):
        caplog.set_level(logging.WARNING, name)  # Dask's logging config raises some levels
        logging.getLogger(name).error("bad request %s", "/\x1b[31mred\x1b]0;title\x07")
    assert len(caplog.records) == 3
    for record in caplog.records:
        text = record.getMessage()
        assert "\x1b" not in text and "\x07" not in text and "\\x1b[31mred" in text


def test_host_and_origin_rules():
    assert allowed_host("127.0.0.1:7000", 7000) and allowed_host("[::1]:7000", 7000)
    assert not allowed_host("127.0.0.1", 7000) and not allowed_host(None, 7000)
    assert allowed_host("localhost", 80)
    assert allowed_origin("http://localhost:7000", 7000)
    assert not allowed_origin("https://127.0.0.1:7000", 7000)
    assert not allowed_origin("http://127.0.0.1:7000/x", 7000)
    assert not allowed_origin("null", 7000)
