"""What one dashboard page costs the machine, per process, at each 3D pixel ratio.

For each run and each pixel ratio (interleaved, so that a change in the shared host's
speed falls on every ratio alike), a fresh browser context opens the dashboard with
viser's ``?fixedDpr=R``, waits until the table and the plots are drawn ("load"), then
leaves the page idle for ``--idle`` seconds ("idle"). The CPU time of chromium's
processes (browser, renderer, GPU process) and of the dashboard's server over each
phase comes from ``/proc/<pid>/stat``; the table gives each ratio's median and range
and the idle phase's ratio to the first ratio's.

The tests' pages draw the 3D view at ``PIXEL_RATIO`` (``tests/conftest.py``) because
of this figure: software WebGL (swiftshader, as in the tests and on a machine without a
GPU) spends a frame's time on its pixels, and viser's page draws an idle view once a
second. The chromium flags are the tests' (``--webgl-antialiasing-mode=none`` among
them).

Usage::

    python benchmarks/page_cpu.py                     # ratios 1 and 0.5, 3 runs, 8 s idle
    python benchmarks/page_cpu.py --ratios 1 0.5 0.25 --runs 5 --viewport 1280x720
    python benchmarks/page_cpu.py --ratios 0.5 --runs 1 --js-profile
    python benchmarks/page_cpu.py --quick             # the smoke test: one page, 2 s idle

``--js-profile`` adds one more page, at the last ratio, with V8's sampling profiler on
the renderer's main thread from the address until the page is drawn, and prints that
time by what ran: viser's client (its bundle, unpacked from the page and run as one
inline module, so it has no URL and no code cache), plotly.js (sent by viser over the
websocket and run as one script), the page's own scripts, and the native work (layout,
style, compiling) and garbage collection that no script is charged with.

It is not a test: it prints the figures and exits 0 unless the page failed to load.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import statistics
import sys
from pathlib import Path

from latency import CHROMIUM_ARGS, start_server

TEST_ARGS = [*CHROMIUM_ARGS, "--webgl-antialiasing-mode=none"]
LOADED_JS = ("() => !!document.querySelector('.recs-table[data-rev]') && "
             "document.querySelectorAll('.js-plotly-plot').length >= 3")
TICKS = os.sysconf("SC_CLK_TCK")


def _stat(pid: int) -> tuple[int, float] | None:
    """(parent pid, user + system CPU [s]) of ``pid``, or None once it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()  # after "pid (comm) "
    return int(fields[1]), (int(fields[11]) + int(fields[12])) / TICKS


def _kind(pid: int, server: int) -> str:
    if pid == server:
        return "server"
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return "other"
    argv = [arg for arg in raw.split(b"\0") if arg]
    if len(argv) == 1:  # chromium's children rewrite their title: one string, spaces
        argv = argv[0].split(b" ")
    if not argv or "chrom" not in os.path.basename(argv[0].decode(errors="replace")):
        return "other"
    for arg in argv:
        if arg.startswith(b"--type="):
            return arg[7:].decode()
    return "browser"


def cpu_by_process(root: int, server: int) -> dict[int, tuple[str, float]]:
    """``{pid: (kind, CPU time so far [s])}`` of every live process under ``root`` (but
    ``root``) and of ``server``; the kinds are ``browser``, ``renderer``,
    ``gpu-process``, …, ``server`` and ``other``."""
    parents: dict[int, int] = {}
    times: dict[int, float] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (found := _stat(int(entry.name))) is not None:
            parents[int(entry.name)], times[int(entry.name)] = found
    out: dict[int, tuple[str, float]] = {}
    for pid, seconds in times.items():
        ancestor = pid
        while ancestor not in (root, server, 0, 1) and ancestor in parents:
            ancestor = parents[ancestor]
        if ancestor in (root, server) and pid != root:
            out[pid] = (_kind(pid, server), seconds)
    return out


def _spent(before: dict[int, tuple[str, float]], after: dict[int, tuple[str, float]]
           ) -> dict[str, float]:
    """CPU [s] spent between two :func:`cpu_by_process` samples, by kind: per process
    alive at the second (a process gone by then, such as a closed page's renderer, is
    left out rather than subtracted)."""
    out: dict[str, float] = {}
    for pid, (kind, seconds) in after.items():
        out[kind] = out.get(kind, 0.0) + seconds - before.get(pid, (kind, 0.0))[1]
    return out


@contextlib.contextmanager
def chromium_browser(chromium: str):
    """Headless chromium with the tests' flags, closed on the way out."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium, args=TEST_ARGS)
        try:
            yield browser
        finally:
            browser.close()


def _load(page, url: str, ratio: float) -> None:
    """Open the dashboard at 3D pixel ratio ``ratio`` and wait until it is drawn."""
    page.goto(f"{url}/?fixedDpr={ratio:g}")
    page.wait_for_function(LOADED_JS, timeout=120_000)


def measure(browser, url: str, server_pid: int, ratios: list[float], runs: int,
            idle_s: float, viewport: tuple[int, int]) -> dict[float, list[dict]]:
    """Per ratio, one ``{"load": {kind: s}, "idle": {kind: s}}`` per run."""
    found: dict[float, list[dict]] = {ratio: [] for ratio in ratios}
    me = os.getpid()
    for _ in range(runs):
        for ratio in ratios:
            context = browser.new_context(
                viewport={"width": viewport[0], "height": viewport[1]})
            start = cpu_by_process(me, server_pid)
            page = context.new_page()
            _load(page, url, ratio)
            loaded = cpu_by_process(me, server_pid)
            page.wait_for_timeout(idle_s * 1e3)
            done = cpu_by_process(me, server_pid)  # (before the renderer is gone)
            canvas = page.evaluate("() => Math.max(0, ...[...document."
                                   "querySelectorAll('canvas')].map(c => c.width))")
            context.close()
            found[ratio].append({"load": _spent(start, loaded),
                                 "idle": _spent(loaded, done), "canvas_px": canvas})
    return found


def _script_name(source_head: str, length: int, url: str) -> str:
    if "* plotly.js v" in source_head:  # (viser runs it wrapped in a function)
        return "plotly.js"
    if url.startswith("wasm://"):
        return "zstd (wasm)"
    if url.startswith("http"):
        return "the page's own scripts"
    if not url and length > 1_000_000:
        return "viser's client"
    return "other scripts"


NATIVE = {"(program)": "native (layout, style, compiling)",
          "(garbage collector)": "garbage collection"}


def js_profile(browser, url: str, ratio: float, viewport: tuple[int, int]
               ) -> tuple[float, dict[str, float]]:
    """(the load's wall time [s], {what ran: main-thread time [s]}) of one fresh page,
    sampled by V8's profiler every 250 µs from the address until the page is drawn."""
    context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
    page = context.new_page()
    cdp = context.new_cdp_session(page)
    scripts: dict[str, tuple[int, str]] = {}
    cdp.on("Debugger.scriptParsed", lambda event: scripts.__setitem__(
        event["scriptId"], (event.get("length", 0), event.get("url", ""))))
    cdp.send("Debugger.enable")
    cdp.send("Profiler.enable")
    cdp.send("Profiler.setSamplingInterval", {"interval": 250})
    cdp.send("Profiler.start")
    _load(page, url, ratio)
    profile = cdp.send("Profiler.stop")["profile"]
    names = {}
    for script_id, (length, address) in scripts.items():
        head = "" if address.startswith("wasm://") else cdp.send(
            "Debugger.getScriptSource", {"scriptId": script_id})["scriptSource"][:200]
        names[script_id] = _script_name(head, length, address)
    context.close()
    frames = {node["id"]: node["callFrame"] for node in profile["nodes"]}
    spent: dict[str, float] = {}
    for sample, delta_us in zip(profile["samples"], profile["timeDeltas"], strict=True):
        frame = frames[sample]
        if frame["functionName"] == "(idle)":
            continue
        name = names.get(frame.get("scriptId", "0"))
        if name is None:  # no script: a native entry, or a built-in called from one
            name = NATIVE.get(frame["functionName"], "other native")
        spent[name] = spent.get(name, 0.0) + delta_us * 1e-6
    span = (profile["endTime"] - profile["startTime"]) * 1e-6
    return span, spent


def report_js(span: float, spent: dict[str, float], ratio: float) -> None:
    busy = sum(spent.values())
    print(f"one more page at ratio {ratio:g}, V8's profiler on the renderer's main thread "
          f"from the address until drawn: {span:.2f} s, {busy:.2f} s of it busy")
    for name, seconds in sorted(spent.items(), key=lambda item: -item[1]):
        print(f"  {seconds:6.2f} s  {100 * seconds / busy:4.1f} %  {name}")


def report(found: dict[float, list[dict]], idle_s: float, viewport: tuple[int, int]) -> None:
    kinds = ("renderer", "gpu-process", "browser", "server")
    print(f"one dashboard page at {viewport[0]}×{viewport[1]}, {len(next(iter(found.values())))}"
          f" run(s) per ratio, interleaved; CPU [core-s], median (min–max)")
    first = None
    for ratio, rows in found.items():
        for phase in ("load", "idle"):
            totals = [sum(row[phase].values()) for row in rows]
            each = {kind: statistics.median(row[phase].get(kind, 0.0) for row in rows)
                    for kind in kinds}
            each["the rest"] = statistics.median(
                sum(v for k, v in row[phase].items() if k not in kinds) for row in rows)
            parts = ", ".join(f"{kind} {seconds:.2f}" for kind, seconds in each.items())
            label = f"{phase} ({idle_s:g} s)" if phase == "idle" else phase
            print(f"  ratio {ratio:<5g} {label:<11} {statistics.median(totals):6.2f} "
                  f"({min(totals):.2f}–{max(totals):.2f})   {parts}")
        idle = statistics.median(sum(row["idle"].values()) for row in rows)
        first = idle if first is None else first
        print(f"  ratio {ratio:<5g} canvas width {rows[0]['canvas_px']} px; idle against "
              f"the first ratio's: {idle / first:.2f}")


def _viewport(text: str) -> tuple[int, int]:
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--viewport: WIDTHxHEIGHT in px, not {text!r}") from None
    if not (320 <= width <= 4000 and 240 <= height <= 4000):
        raise argparse.ArgumentTypeError(
            f"--viewport: width 320–4000 px and height 240–4000 px, not {text!r}")
    return width, height


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ratios", type=float, nargs="+", default=[1.0, 0.5],
                        help="3D pixel ratios (viser's fixedDpr), 0.1–3")
    parser.add_argument("--runs", type=int, default=3, help="runs per ratio, 1–50")
    parser.add_argument("--idle", type=float, default=8.0, help="idle seconds, 0–120")
    parser.add_argument("--viewport", type=_viewport, default=(1600, 1000),
                        help="WIDTHxHEIGHT [px] (default 1600x1000)")
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    parser.add_argument("--js-profile", action="store_true",
                        help="one more page: its load's main-thread time by script")
    parser.add_argument("--quick", action="store_true",
                        help="the smoke test of the benchmarks: one page at 0.5, 2 s idle, "
                             "and --js-profile")
    args = parser.parse_args(argv)
    if args.quick:
        args.ratios, args.runs, args.idle, args.js_profile = [0.5], 1, 2.0, True
    for name, value, low, high in (("--runs", args.runs, 1, 50), ("--idle", args.idle, 0, 120),
                                   *(("--ratios", r, 0.1, 3.0) for r in args.ratios)):
        if not low <= value <= high:
            parser.error(f"{name} must be {low}–{high}, not {value:g}")
    process, url, _log = start_server()
    try:
        with chromium_browser(args.chromium) as browser:
            found = measure(browser, url, process.pid, args.ratios, args.runs, args.idle,
                            args.viewport)
            profiled = (js_profile(browser, url, args.ratios[-1], args.viewport)
                        if args.js_profile else None)
    finally:
        process.send_signal(signal.SIGTERM)
        process.wait(15)
    report(found, args.idle, args.viewport)
    if profiled is not None:
        report_js(*profiled, args.ratios[-1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
