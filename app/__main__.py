"""``python -m app [--host HOST] [--port PORT]``: run the dashboard (same as ``recs serve``)."""

from __future__ import annotations

import argparse
import sys

from .server import serve


def main(argv: list[str] | None = None) -> int:
    """Parse the flags of ``recs serve`` and run :func:`app.server.serve`."""
    parser = argparse.ArgumentParser(prog="python -m app", description="Run the RECS "
                                     "Explorer dashboard (a viser server).")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (0.0.0.0: every interface)")
    parser.add_argument("--port", type=int, default=8080, help="TCP port")
    args = parser.parse_args(argv)
    return serve(host=args.host, port=args.port)


if __name__ == "__main__":
    sys.exit(main())
