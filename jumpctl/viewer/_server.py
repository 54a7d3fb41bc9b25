"""Start a meshcat server on a chosen web port (meshcat's own launcher cannot choose it).

Run as ``python -m jumpctl.viewer._server [--port N]``; prints ``zmq_url=...`` and
``web_url=...`` like ``meshcat-server``, or ``error=port N is busy`` and exits with status 3.
"""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    """Serve until killed."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, default=None)
    a = ap.parse_args(argv)
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    try:
        bridge = ZMQWebSocketBridge(port=a.port)
    except OSError as exc:
        print(f"error=port {a.port} is busy ({exc.strerror})", flush=True)
        return 3
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
