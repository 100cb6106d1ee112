"""The ``recs`` console script: the model's commands plus the dashboard's.

:mod:`recs_model.cli` builds the parser of ``cases``, ``export`` and ``calibrate``; this
module adds ``serve`` (run the dashboard) and ``health`` (the Docker HEALTHCHECK), so
that the model package never imports the app.
"""

from __future__ import annotations

import sys

from recs_model.cli import UsageError, build_parser, run


def cmd_serve(args) -> int:
    """Run the dashboard until SIGINT or SIGTERM (:func:`app.server.serve`); with
    ``--set PATH=VALUE …`` every session opens at that scenario (:mod:`app.scenario`)."""
    import os

    from .scenario import START_VARIABLE, parse_changes
    from .server import serve

    items = list(args.assign or [])
    if items:
        _changes, problems = parse_changes(items)
        if problems:
            raise UsageError("--set: " + "; ".join(problems))
        os.environ[START_VARIABLE] = "\n".join(items)
    return serve(host=args.host, port=args.port)


def dashboard_answers(url: str, timeout: float = 5.0) -> str:
    """Why ``url`` does not serve the dashboard's page (200 with HTML), or "" if it does.

    The Docker HEALTHCHECK (``recs health``), the proxy test and the soak all ask this,
    of a replica or of nginx's ``/healthz``.
    """
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(url, timeout=timeout) as response:
            body = response.read(4096).decode("utf-8", "replace")
            ok = response.status == 200 and "<html" in body.lower()
    except (urllib.error.URLError, OSError) as err:
        return f"{url} does not answer ({err})"
    return "" if ok else f"{url} answered, but not with the dashboard page"


def replica_health(host: str, port: int, timeout: float = 5.0) -> tuple[str, str]:
    """A replica's own answer: ``("ok" | "full" | "down", line)``.

    ``/healthz`` of the replica (:meth:`app.server.Sessions.health`) says how many
    sessions it holds and how many are free; a full replica still works, it has no
    room. A server without that answer is checked by its page (:func:`dashboard_answers`).
    """
    import urllib.error
    import urllib.request

    url = f"http://{host}:{port}/healthz"
    try:
        with urllib.request.urlopen(url, timeout=timeout) as response:
            text = response.read(512).decode("utf-8", "replace").strip()
    except urllib.error.HTTPError as err:
        text = err.read(512).decode("utf-8", "replace").strip()
        if err.code == 503 and text.startswith("full"):
            return "full", f"{text} at {url}"
        if err.code != 404:
            return "down", f"{url} answered {err.code}"
        problem = dashboard_answers(f"http://{host}:{port}/", timeout)
        return ("down", problem) if problem else ("ok", f"http://{host}:{port}/")
    except (urllib.error.URLError, OSError) as err:
        return "down", f"{url} does not answer ({err})"
    if not text.startswith("ok"):
        return "down", f"{url} answered, but not with the sessions held"
    return "ok", f"{text} at {url}"


def cmd_health(args) -> int:
    """Exit 0 if the dashboard answers on the port (the Docker HEALTHCHECK), printing
    the sessions it holds and has free ("full" when none is: it works, it has no room);
    2 if it does not answer."""
    state, line = replica_health(args.host, args.port, args.timeout)
    if state == "down":
        raise UsageError(f"health: {line}")
    print(line if line.startswith(("ok", "full")) else f"{state} {line}")
    return 0


def add_app_commands(sub) -> None:
    """Add ``serve`` and ``health`` to the subparsers ``sub``."""
    p = sub.add_parser("serve", help="run the dashboard")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument("--set", dest="assign", action="append", metavar="PATH=VALUE",
                   help="open every session at this scenario, e.g. --set "
                   "scenario.v0_kmh=50 (repeatable; a page's URL query "
                   "?scenario.v0_kmh=50&scenario.distance_m=40 does the same)")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("health", help="check that a dashboard answers (exit 0) or not (2)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument("--timeout", type=float, default=4.0, help="seconds")
    p.set_defaults(func=cmd_health)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``recs`` console script."""
    return run(build_parser("recs", extra=add_app_commands), argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
