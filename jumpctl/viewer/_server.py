"""Start a meshcat server on a chosen web port (meshcat's own launcher cannot choose it).

Run as ``python -m jumpctl.viewer._server [--port N] [--host ADDRESS]``; prints
``zmq_url=...`` and ``web_url=...`` like ``meshcat-server``, or ``error=port N is busy`` and
exits with status 3. The web server listens on ``--host`` only (default 127.0.0.1: meshcat's
own server listens on every interface), and the process ends when its parent does (Linux).
"""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import sys


def main(argv: list[str] | None = None) -> int:
    """Serve until killed."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, default=None)
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--parent", type=int, default=None, help="pid to die with")
    a = ap.parse_args(argv)
    if a.parent is not None and sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None).prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover
            pass
        if os.getppid() != a.parent:
            return 0
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LocalBridge(ZMQWebSocketBridge):
        """meshcat's bridge, its web server bound to ``host`` only."""

        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=self.host, **kw)
            return app

    try:
        bridge = LocalBridge(host=a.host, port=a.port)
    except OSError as exc:
        print(f"error=port {a.port} is busy ({exc.strerror})", flush=True)
        return 3
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        bridge.run()
    except (KeyboardInterrupt, SystemExit):
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
