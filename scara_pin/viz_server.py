"""The meshcat server that scara-pin starts: bound to one address, tied to its parent.

meshcat 0.3.2's own server binds its web port on every interface (tornado's
``listen(port)``) and runs in a session of its own, so it outlives a killed
parent. This one is meshcat's ``ZMQWebSocketBridge`` with three changes:

- the HTTP/websocket server listens on ``--host`` only (default 127.0.0.1), and
  the ZeroMQ command socket always on 127.0.0.1;
- a websocket is accepted only when its ``Origin`` (if any) names the host that
  was connected to, so that a web page from elsewhere cannot read the scene;
- the process exits when its parent dies (``PR_SET_PDEATHSIG`` on Linux, and a
  watchdog on the parent PID everywhere).

Run as ``python -m scara_pin.viz_server --host H --parent PID``; it prints
``zmq_url=...`` and ``web_url=...`` as meshcat's server does.
"""

from __future__ import annotations

import argparse
import sys
from urllib.parse import urlparse

import tornado.web
from meshcat.servers import zmqserver as zs

from .processes import die_with_parent

LOOPBACK = ("127.0.0.1", "localhost", "::1")


def make_bridge(host: str):
    """A meshcat ZMQWebSocketBridge whose web server listens on ``host`` only."""
    class OriginCheckedHandler(zs.WebSocketHandler):
        def check_origin(self, origin: str) -> bool:
            netloc = urlparse(origin).netloc.lower()
            return netloc == self.request.headers.get("Host", "").lower()

    class Bridge(zs.ZMQWebSocketBridge):
        def make_app(self):
            app = tornado.web.Application([
                (r"/static/(.*)", zs.StaticFileHandlerNoCache,
                 {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}),
                (r"/", OriginCheckedHandler, {"bridge": self}),
            ])
            listen = app.listen

            def listen_on_host(port, **kwargs):
                return listen(port, address=host, **kwargs)

            app.listen = listen_on_host
            return app

    bridge = Bridge(host="127.0.0.1")  # the ZeroMQ socket
    shown = host if host not in ("0.0.0.0", "::", "") else "127.0.0.1"
    if ":" in shown:
        shown = f"[{shown}]"
    bridge.web_url = f"http://{shown}:{bridge.fileserver_port}/static/"
    return bridge


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="scara-pin's meshcat server")
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--parent", type=int, default=None)
    args = ap.parse_args(argv)
    if args.parent is not None:
        die_with_parent(args.parent)
    bridge = make_bridge(args.host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
