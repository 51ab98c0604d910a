"""The meshcat server process of the umsctl viewer, bound to the host it is given.

meshcat's own launcher (``python -m meshcat.servers.zmqserver``) listens on all interfaces and
has no host option. This script reuses its bridge class (the tornado app that serves the
viewer page and the WebSocket, and the ZeroMQ socket that receives the scene commands) but binds
the sockets itself:

* HTTP/WebSocket on ``--host`` (``127.0.0.1`` unless the user opens it deliberately);
* ZeroMQ always on ``127.0.0.1`` with a port picked by the kernel: the command channel has no
  authentication and never leaves the machine.

It is started by :func:`umsctl.viz.server.start_viewer` and run by file path, not with
``-m``, so that it imports neither umsctl nor Pinocchio. It reports on stdout, one line each:
``busy=PORT`` for every port it skipped, then ``zmq_url=...`` and ``web_url=...``, or
``error=MESSAGE`` before exiting with status 1. It stops on SIGTERM or SIGINT, and by itself
when its parent process goes away.
"""

from __future__ import annotations

import argparse
import errno
import os
import signal
import sys

import tornado.ioloop
import zmq
from meshcat.servers.tree import SceneTree
from meshcat.servers.zmqserver import ZMQWebSocketBridge

#: How many consecutive ports to try when no explicit port is given.
PORT_ATTEMPTS = 100


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's ZMQ/WebSocket bridge with explicit bind addresses.

    Parameters
    ----------
    host : str
        Address the HTTP/WebSocket server listens on.
    port : int
        First port to try.
    search : bool
        Try ``port, port + 1, ...`` (up to :data:`PORT_ATTEMPTS`) when a port is in use;
        otherwise fail on the first.
    """

    def __init__(self, host: str, port: int, search: bool):
        # Same state as ZMQWebSocketBridge.__init__ (meshcat 0.3.2), minus its binds.
        self.host = host
        self.websocket_pool = set()
        self.app = self.make_app()
        self.ioloop = tornado.ioloop.IOLoop.current()
        self.tree = SceneTree()
        self.zmq_socket, self.zmq_stream, _ = self.setup_zmq("tcp://127.0.0.1:*")
        self.zmq_url = self.zmq_socket.getsockopt(zmq.LAST_ENDPOINT).decode()
        for candidate in range(port, port + (PORT_ATTEMPTS if search else 1)):
            try:
                self.app.listen(candidate, address=host)
            except OSError as exc:
                if exc.errno != errno.EADDRINUSE:
                    raise
                print(f"busy={candidate}", flush=True)
                continue
            self.fileserver_port = candidate
            break
        else:
            raise OSError(errno.EADDRINUSE, f"no free port in {port}..{candidate}")
        shown = "127.0.0.1" if host in ("", "0.0.0.0", "::") else host
        if ":" in shown:
            shown = f"[{shown}]"
        self.web_url = f"http://{shown}:{self.fileserver_port}/static/"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", required=True)
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--search", action="store_true", help="try the next ports if busy")
    parser.add_argument("--parent", type=int, required=True, help="exit when this pid is gone")
    args = parser.parse_args()
    try:
        bridge = LoopbackBridge(args.host, args.port, args.search)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE and not args.search:
            print(f"error=port {args.port} on {args.host} is in use", flush=True)
        else:
            print(f"error=cannot listen on {args.host}:{args.port} ({exc.strerror or exc})", flush=True)
        return 1
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    loop = bridge.ioloop

    def stop(*_):
        loop.add_callback_from_signal(loop.stop)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)

    def watch_parent():
        if os.getppid() != args.parent:
            loop.stop()

    tornado.ioloop.PeriodicCallback(watch_parent, 500).start()
    # Startup is reported; from here on meshcat prints every WebSocket open/close, which
    # would fill the parent's pipes: send it nowhere.
    sys.stdout = sys.stderr = open(os.devnull, "w")
    loop.start()
    return 0


if __name__ == "__main__":
    sys.exit(main())
