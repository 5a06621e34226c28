"""A meshcat server that listens on the loopback interface only, and ZMQ connections that time out.

meshcat 0.3's own launcher (``meshcat.Visualizer(zmq_url=None)``) binds its HTTP/WebSocket server
to every interface (Tornado's ``listen(port)`` means ``0.0.0.0`` and ``[::]``) and its ZMQ requests
block forever when nobody answers. Here:

* :func:`start_server` runs ``python -m smm_dynamics.viz.server``: meshcat's
  ``ZMQWebSocketBridge`` with ``host="127.0.0.1"`` (ZMQ on ``tcp://127.0.0.1``) and its Tornado
  application bound to ``127.0.0.1`` as well; the process is ended by :meth:`Server.stop`
  (also registered with ``atexit``).
* :func:`connect` opens a ``meshcat.Visualizer`` on a ZMQ URL whose every request gives up after
  ``timeout`` seconds with :class:`~smm_dynamics.exceptions.ViewerConnectionError`.
"""

from __future__ import annotations

import atexit
import os
import selectors
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import meshcat
import meshcat.servers.zmqserver as zmqserver
import tornado.web
import zmq

from smm_dynamics.exceptions import ViewerConnectionError

__all__ = ["LOOPBACK", "Server", "connect", "start_server"]

#: The only address the viewer's sockets are bound to.
LOOPBACK = "127.0.0.1"

#: Default seconds to wait for the server to start or to answer one request.
DEFAULT_TIMEOUT = 10.0


class _LoopbackApp(tornado.web.Application):
    """Tornado application whose ``listen`` binds the loopback address whatever the caller asks."""

    def listen(self, port: int, address: str | None = None, **kwargs: object) -> object:
        return super().listen(port, address=LOOPBACK, **kwargs)


class _LoopbackBridge(zmqserver.ZMQWebSocketBridge):
    """meshcat's ZMQ/WebSocket bridge with the HTTP server on ``127.0.0.1`` only."""

    def make_app(self) -> tornado.web.Application:
        return _LoopbackApp(
            [
                (
                    r"/static/(.*)",
                    zmqserver.StaticFileHandlerNoCache,
                    {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
                ),
                (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
            ]
        )


@dataclass
class Server:
    """A running loopback meshcat server (subprocess).

    Attributes:
        zmq_url: ``tcp://127.0.0.1:PORT`` for :func:`connect`.
        web_url: ``http://127.0.0.1:PORT/static/``, the page to open.
        process: The server process.
    """

    zmq_url: str
    web_url: str
    process: subprocess.Popen[bytes] = field(repr=False)

    def stop(self, timeout: float = 5.0) -> None:
        """End the server process (SIGTERM, then SIGKILL after ``timeout`` seconds) and reap it."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                stream.close()


def _read_line(proc: subprocess.Popen[bytes], deadline: float, what: str, timeout: float) -> str:
    """One non-empty line of the server's (unbuffered) stdout, waiting until ``deadline`` at most."""
    assert proc.stdout is not None
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not sel.select(left):
                raise ViewerConnectionError("server subprocess", timeout, f"no {what} printed in time")
            line = proc.stdout.readline().decode("utf-8", "replace").strip()
            if line:
                return line
            if proc.poll() is not None:
                err = ""
                if proc.stderr is not None and proc.stderr.seekable():
                    proc.stderr.seek(0)
                    err = proc.stderr.read().decode("utf-8", "replace")
                raise ViewerConnectionError("server subprocess", 0.0, f"exited with {proc.returncode}: {err[-300:]}")
    finally:
        sel.close()


def start_server(timeout: float = DEFAULT_TIMEOUT) -> Server:
    """Start a meshcat server bound to 127.0.0.1 (HTTP, WebSocket and ZMQ).

    Args:
        timeout: Seconds to wait for the server to print its URLs.

    Returns:
        The running :class:`Server`; call :meth:`Server.stop` to end it.

    Raises:
        ViewerConnectionError: The process exited or printed nothing within ``timeout``.
    """
    cmd = [sys.executable, "-u", "-m", "smm_dynamics.viz.server"]
    # bufsize=0: readline() must not pull the second line into a buffer the selector cannot see
    # stderr to a file, not a pipe nobody reads (the server logs every browser connection there)
    err = tempfile.TemporaryFile()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, env=dict(os.environ), bufsize=0)
    proc.stderr = err  # type: ignore[assignment]
    server = Server("", "", proc)
    atexit.register(server.stop)
    deadline = time.monotonic() + timeout
    try:
        server.zmq_url = _read_line(proc, deadline, "zmq_url", timeout).removeprefix("zmq_url=")
        server.web_url = _read_line(proc, deadline, "web_url", timeout).removeprefix("web_url=")
    except BaseException:
        server.stop()
        raise
    return server


class _TimeoutWindow(meshcat.visualizer.ViewerWindow):
    """meshcat's ``ViewerWindow`` with send/receive timeouts on its ZMQ REQ socket."""

    def __init__(self, zmq_url: str, timeout: float, server: Server | None, web_url: str | None) -> None:
        self.zmq_url = zmq_url
        self.timeout = float(timeout)
        self.server = server
        self.server_proc = None if server is None else server.process
        self.connect_zmq()
        if web_url is None:
            web_url = self.request_web_url()
            self.connect_zmq()  # meshcat reconnects after asking for the URL (see its ViewerWindow)
        self.web_url = web_url

    def connect_zmq(self) -> None:
        old = getattr(self, "zmq_socket", None)
        if old is not None:
            old.close(linger=0)
        sock = self.context.socket(zmq.REQ)
        ms = max(1, int(self.timeout * 1000))
        for opt, val in ((zmq.RCVTIMEO, ms), (zmq.SNDTIMEO, ms), (zmq.LINGER, 0)):
            sock.setsockopt(opt, val)
        try:
            sock.connect(self.zmq_url)
        except zmq.ZMQError as exc:
            sock.close(linger=0)
            raise ViewerConnectionError(self.zmq_url, self.timeout, f"bad ZMQ address: {exc}") from None
        self.zmq_socket = sock

    def _guarded(self, fn: object, *args: object) -> object:
        try:
            return fn(*args)  # type: ignore[operator]
        except zmq.Again:
            self.connect_zmq()  # a REQ socket that missed its reply cannot send again
            raise ViewerConnectionError(self.zmq_url, self.timeout, "no reply") from None
        except zmq.ZMQError as exc:
            raise ViewerConnectionError(self.zmq_url, self.timeout, str(exc)) from None

    def request_web_url(self) -> str:
        return str(self._guarded(super().request_web_url))

    def send(self, command: object) -> None:
        self._guarded(super().send, command)

    def get_scene(self) -> str:
        return str(self._guarded(super().get_scene))


def connect(
    zmq_url: str | None = None, *, timeout: float = DEFAULT_TIMEOUT, server: Server | None = None
) -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` whose requests time out.

    Args:
        zmq_url: Address of a running meshcat server (``tcp://127.0.0.1:6000``); ignored if
            ``server`` is given. With neither, a loopback server is started (:func:`start_server`).
        timeout: Seconds each request may take [s], > 0.
        server: A server from :func:`start_server`.

    Returns:
        The visualizer; ``.url()`` is the page to open, ``.window.server`` the started server.

    Raises:
        ViewerConnectionError: The server does not answer within ``timeout``.
    """
    if server is None and zmq_url is None:
        server = start_server(timeout)
    if server is not None:
        window = _TimeoutWindow(server.zmq_url, timeout, server, server.web_url)
    else:
        window = _TimeoutWindow(str(zmq_url), timeout, None, None)
    return meshcat.Visualizer(window=window)


def _main() -> None:  # pragma: no cover - run in the server subprocess
    parent = os.getppid()
    bridge = _LoopbackBridge(host=LOOPBACK)

    def orphaned() -> None:  # the process that started us is gone (even by SIGKILL): end too
        if os.getppid() != parent:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(orphaned, 1000).start()
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":  # pragma: no cover
    _main()
