"""The meshcat server that scara-pin starts: bound to one address, tied to its parent.

meshcat 0.3.2's own server binds its web port on every interface (tornado's
``listen(port)``) and runs in a session of its own, so it outlives a killed
parent. This one is meshcat's ``ZMQWebSocketBridge`` with three changes:

- the HTTP/websocket server listens on ``--host`` only (default 127.0.0.1), and
  the ZeroMQ command socket always on 127.0.0.1;
- a websocket is accepted only when its ``Host`` header and its ``Origin`` (if
  any, with the ``http`` scheme) name an address the server listens on
  (:func:`allowed_netlocs`): the loopback names with the port for a loopback or
  wildcard ``--host``, else that host alone. A DNS-rebinding page
  (``Host: evil.example``) or another scheme cannot read the scene;
- the process exits when its parent dies (``PR_SET_PDEATHSIG`` on Linux, and a
  watchdog on the parent PID everywhere).

Run as ``python -m scara_pin.viz.server --host H --parent PID``; it prints
``zmq_url=...`` and ``web_url=...`` as meshcat's server does.
"""

from __future__ import annotations

import argparse
import sys
from urllib.parse import urlparse

import tornado.web
from meshcat.servers import zmqserver as zs

from ..core.processes import die_with_parent

LOOPBACK = ("127.0.0.1", "localhost", "::1")
WILDCARD = ("0.0.0.0", "::", "")


def _netloc(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def allowed_netlocs(host: str, port: int) -> frozenset[str]:
    """The ``host:port`` values a websocket's Host and Origin may name: the loopback
    names for a loopback or wildcard ``host``, else ``host`` alone (lower case)."""
    names = LOOPBACK if host in LOOPBACK or host in WILDCARD else (host,)
    return frozenset(_netloc(h.lower(), port) for h in names)


def origin_allowed(origin: str | None, host_header: str, allowed: frozenset[str]) -> bool:
    """Whether a websocket request may read the scene: its Host header is allowed, and
    its Origin, if it has one, is ``http://`` and an allowed ``host:port``."""
    if host_header.lower() not in allowed:
        return False
    if origin is None:
        return True  # not a browser: a browser always sends Origin on a websocket
    parsed = urlparse(origin)
    return parsed.scheme == "http" and parsed.netloc.lower() in allowed


#: How long the viewer's web server keeps a connection that sends no request [s] (a
#: websocket, once open, is not idle: it stays).
IDLE_CONNECTION_S = 10.0


def make_bridge(host: str, idle_s: float = IDLE_CONNECTION_S):
    """A meshcat ZMQWebSocketBridge whose web server listens on ``host`` only and closes
    a connection idle for ``idle_s`` seconds."""
    class OriginCheckedHandler(zs.WebSocketHandler):
        def prepare(self):
            # here, not only in check_origin: tornado skips check_origin when the
            # browser says Sec-Fetch-Site: same-origin (true of a rebinding page) or
            # when Origin's host equals Host, whatever the scheme
            if not self.check_origin(self.request.headers.get("Origin")):
                raise tornado.web.HTTPError(403)

        def check_origin(self, origin: str | None) -> bool:
            return origin_allowed(origin, self.request.headers.get("Host", ""),
                                  self.bridge.allowed_netlocs)

    class Bridge(zs.ZMQWebSocketBridge):
        def make_app(self):
            app = tornado.web.Application([
                (r"/static/(.*)", zs.StaticFileHandlerNoCache,
                 {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}),
                (r"/", OriginCheckedHandler, {"bridge": self}),
            ])
            listen = app.listen

            def listen_on_host(port, **kwargs):
                # a connection that sends no request (or idles between requests) is
                # closed after idle_s, not kept for tornado's hour
                kwargs.setdefault("idle_connection_timeout", idle_s)
                return listen(port, address=host, **kwargs)

            app.listen = listen_on_host
            return app

    bridge = Bridge(host="127.0.0.1")  # the ZeroMQ socket
    bridge.allowed_netlocs = allowed_netlocs(host, bridge.fileserver_port)
    shown = host if host not in WILDCARD else "127.0.0.1"
    if ":" in shown:
        shown = f"[{shown}]"
    bridge.web_url = f"http://{shown}:{bridge.fileserver_port}/static/"
    return bridge


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="scara-pin's meshcat server")
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--parent", type=int, default=None)
    ap.add_argument("--idle-seconds", type=float, default=IDLE_CONNECTION_S,
                    help="close a connection that sends no request for this long [s]")
    args = ap.parse_args(argv)
    if args.parent is not None:
        die_with_parent(args.parent)
    bridge = make_bridge(args.host, args.idle_seconds)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
