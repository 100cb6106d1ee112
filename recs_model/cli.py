"""The ``recs`` command: cases table, exports, calibration, and the dashboard server.

Examples
--------
::

    recs cases --format json
    recs export --out results/ && recs cases --config results/parameters.json
    recs calibrate --target energy
    recs serve --port 8080
    recs health --port 8080
"""

from __future__ import annotations

import argparse
import json
import sys

from .params import Parameters, load_parameters

EXIT_USAGE = 2


class UsageError(Exception):
    """A user error: printed as one line, exit status 2."""


def _params(args) -> Parameters:
    if getattr(args, "config", None) is None:
        return Parameters()
    try:
        return load_parameters(args.config)
    except ValueError as err:
        raise UsageError(f"config error: {err}") from None


def _table_text(table) -> str:
    head = (f"{'case':<4} {'k':>6} {'traj':>4} {'t1 [s]':>7} {'paper t1':>8} {'X [m]':>7} "
            f"{'W ref [kWs]':>11} {'W sim [kWs]':>11} {'paper [kWs]':>11} {'gain [%]':>8}")
    lines = [f"kopt = {table.k_opt:.4f}", head, "-" * len(head)]
    for c in table.cases:
        d = c.to_dict()
        lines.append(
            f"{d['case']:<4} {d['k']:>6.3f} {d['trajectory']:>4d} {d['t1_s']:>7.2f} "
            f"{d['paper_t1_s']:>8.2f} {d['sim_distance_m']:>7.2f} {d['energy_kws']:>11.2f} "
            f"{d['sim_energy_kws']:>11.2f} {d['paper_sim_energy_kws']:>11.2f} "
            f"{d['gain_percent']:>8.2f}")
        lines.extend(f"     warning: {w}" for w in c.warnings)
    return "\n".join(lines)


def cmd_cases(args) -> int:
    from .cases import compare_cases
    from .export import summary_csv_text

    table = compare_cases(_params(args))
    if args.format == "json":
        print(json.dumps(table.to_dict(), indent=2))
    elif args.format == "csv":
        sys.stdout.write(summary_csv_text(table))
    else:
        print(_table_text(table))
    return 0


def cmd_export(args) -> int:
    from .cases import compare_cases
    from .export import write_export

    table = compare_cases(_params(args))
    try:
        paths = write_export(table, args.out)
    except OSError as err:
        raise UsageError(f"export error: cannot write to {args.out}: {err.strerror}") from None
    for path in paths:
        print(path)
    return 0


def _parse_targets(items) -> dict[str, float] | None:
    if not items:
        return None
    targets = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            targets[name.strip().upper()] = float(value)
        except ValueError:
            raise UsageError(f"--set: expected CASE=VALUE such as A=18.99, got {item!r}") from None
        if not sep:
            raise UsageError(f"--set: expected CASE=VALUE such as A=18.99, got {item!r}")
    return targets


def cmd_calibrate(args) -> int:
    from .calibrate import calibrate

    params = _params(args)
    kt = {f"motors.{axle}.torque_constant_nm_per_a": value
          for axle, value in (("front", args.kt_front), ("rear", args.kt_rear))
          if value is not None}
    if kt:
        try:
            params = params.updated(kt)
        except ValueError as err:
            from .params import describe_validation_error

            raise UsageError(f"parameter error: {describe_validation_error(err)}") from None
    try:
        result = calibrate(params, target=args.target, targets=_parse_targets(args.set))
    except ValueError as err:
        raise UsageError(f"calibration error: {err}") from None
    m = result.params.motors
    unit = "kWs" if result.target == "energy" else "s"
    print(f"target: {result.target} " + ", ".join(f"{k}={v:g} {unit}"
                                                  for k, v in result.targets.items()))
    for name, motor in (("front", m.front), ("rear", m.rear)):
        print(f"{name}: R = {motor.resistance_ohm:.6g} Ω, Kt = "
              f"{motor.torque_constant_nm_per_a:.6g} N m/A, c = R/Kt² = "
              f"{motor.loss_coefficient:.6g} W/(N m)²")
    print(f"kopt = {result.params.k_opt:.4f}")
    print("residuals (fitted − target): " + ", ".join(
        f"{k}: {v:+.3g} {unit}" for k, v in result.residuals.items()))
    print(_table_text(result.table))
    print("residuals against the paper, all cases (simulated − Table IV, kWs; t1 − Table III, s):")
    for c in result.table.cases:
        d = c.to_dict()
        print(f"  {d['case']}: energy {d['sim_energy_kws'] - d['paper_sim_energy_kws']:+.3f} "
              f"({100 * (d['sim_energy_kws'] / d['paper_sim_energy_kws'] - 1):+.2f} %), "
              f"t1 {d['t1_s'] - d['paper_t1_s']:+.2f}")
    if args.write:
        from .export import parameters_json_text

        with open(args.write, "w", encoding="utf-8") as fh:
            fh.write(parameters_json_text(result.params))
        print(f"wrote {args.write}")
    return 0


def cmd_serve(args) -> int:
    try:
        from app.server import serve
    except ImportError as err:  # pragma: no cover - the app ships with the package
        raise UsageError(f"the dashboard is not installed: {err}") from None
    return serve(host=args.host, port=args.port)


def cmd_health(args) -> int:
    """Exit 0 if a dashboard answers on the port (the Docker HEALTHCHECK)."""
    import urllib.error
    import urllib.request

    url = f"http://{args.host}:{args.port}/"
    try:
        with urllib.request.urlopen(url, timeout=args.timeout) as response:
            body = response.read(4096).decode("utf-8", "replace")
            ok = response.status == 200 and "<html" in body.lower()
    except (urllib.error.URLError, OSError) as err:
        raise UsageError(f"health: {url} does not answer ({err})") from None
    if not ok:
        raise UsageError(f"health: {url} answered, but not with the dashboard page")
    print(f"ok {url}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="recs", description="Regenerative braking of a front/rear-motor EV "
        "(Harada & Fujimoto, AMC 2014): cases A–F, exports, calibration, dashboard.")
    sub = parser.add_subparsers(dest="command", required=True)

    def with_config(p):
        p.add_argument("--config", metavar="FILE", help="JSON parameters (fields left out "
                       "take their defaults; unknown fields are an error)")
        return p

    p = with_config(sub.add_parser("cases", help="the A–F table (Tables III–IV)"))
    p.add_argument("--format", choices=("table", "json", "csv"), default="table")
    p.set_defaults(func=cmd_cases)

    p = with_config(sub.add_parser("export", help="CSV per case, summary, plots, parameters"))
    p.add_argument("--out", metavar="DIR", required=True)
    p.set_defaults(func=cmd_export)

    p = with_config(sub.add_parser("calibrate", help="fit the winding resistances"))
    p.add_argument("--target", choices=("energy", "times"), default="energy",
                   help="energy: simulated energies of A and D (Table IV); times: braking "
                   "times of C and F (Table III)")
    p.add_argument("--set", nargs="+", metavar="CASE=VALUE",
                   help="targets, e.g. A=18.99 D=21.18 [kWs] or C=7.87 F=10.0 [s]")
    p.add_argument("--kt-front", type=float, help="front torque constant [N m/A]")
    p.add_argument("--kt-rear", type=float, help="rear torque constant [N m/A]")
    p.add_argument("--write", metavar="FILE", help="write the fitted parameters as JSON")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("serve", help="run the dashboard")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8080)
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("health", help="check that a dashboard answers (exit 0) or not (2)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument("--timeout", type=float, default=4.0, help="seconds")
    p.set_defaults(func=cmd_health)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``recs`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except UsageError as err:
        print(f"recs: {err}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
