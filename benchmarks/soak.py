"""Soak and abuse test of the dashboard server (not part of the test suite).

``python benchmarks/soak.py [--sessions 20] [--minutes 3] [--cycles 500]`` starts a real
server (``python -m app``) on a free loopback port and drives it with headless websocket
sessions (:mod:`viser_ws`, no browser):

1. ``--sessions`` concurrent sessions change V0, X and k for ``--minutes``; after every
   change the session's own table must show the energies the model computes for its own
   parameters (or, for an infeasible combination, an error message and the old table).
   Reported: the server's own recompute-to-send time of every update (it logs them with
   ``RECS_LOG_TIMING=1``), the latency the clients see from the last change sent to the
   matching table received (queueing included), and errors in the server log.

   With ``--sweepers M`` (``--sweep-points P``), M of the sessions run Explore sweeps
   instead (V0 over P points, Run pressed again as soon as the last one is drawn) in
   every second window of ``--sweep-window`` seconds and sit idle, connected, in the
   others. The live figures are split by whether a sweep was outstanding (Run pressed,
   result not yet drawn) during the update: measured interleaved, the two halves see
   the same load from the rest of the machine. Reported besides: the sweeps drawn,
   their wait for a slot and run times, the most sweeps the server ran at once (never
   more than ``RECS_MAX_PARALLEL_SWEEPS``, taken from the environment) and the longest
   queue a sweeper was shown.
2. ``--cycles`` connect/disconnect cycles (each waits for its dashboard, four at a
   time): server RSS at the start (after 100 warm-up cycles) and at the end.
3. Bad input over the wire: out-of-range, NaN, ±inf, huge and wrongly typed values,
   oversized and malformed uploads, garbage frames; each must produce a clear message
   (or, for a garbage frame, only that connection dropped), the session must stay usable,
   the server must live, and a bystander session must be unaffected.

Traffic goes to 127.0.0.1 only; every loop is bounded in count and time. Exit status 0
when every check passed.
"""

from __future__ import annotations

import argparse
import asyncio
import html
import itertools
import json
import math
import os
import random
import re
import signal
import socket
import statistics
import subprocess
import sys
import time
import uuid
from pathlib import Path

from app.config import load_config
from app.viser_client import ViserClient
from recs_model import Parameters, compare_cases
from recs_model.units import j_to_kws

ROW = re.compile(r"<tr data-case='([A-F])'[^>]*>(.*?)</tr>", re.S)  # infeasible rows too
CELL = re.compile(r"<td[^>]*>(.*?)</td>", re.S)
TAG = re.compile(r"<[^>]+>")
RESULT_REV = re.compile(r"recs-explore-result' data-rev='(\d+)'")
QUEUED = re.compile(r"queued \((\d+) ahead\)")
SLOT_LINE = re.compile(r"explore \S+: slot after ([0-9.]+) ms queued, (\d+) of (\d+) running")
SWEEP_LINE = re.compile(r"explore \S+: sweep of .* (done|cancelled|failed) in ([0-9.]+) ms")
LIVE_TARGET_SERVER_P95_MS = 250.0  # the soak's target of the server's recompute-to-send


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def table_energies(client: ViserClient) -> dict[str, str] | None:
    """Case -> simulated energy as shown (the 'W sim' column), from the results table."""
    for _, content in client.texts():
        if "recs-table" not in content:
            continue
        header = [TAG.sub("", h) for h in re.findall(r"<th>(.*?)</th>", content)]
        col = header.index("W sim [kWs]")
        out = {}
        for case, row in ROW.findall(content):
            cells = [html.unescape(TAG.sub("", c)).strip() for c in CELL.findall(row)]
            out[case] = cells[col]
        return out
    return None


def status_text(client: ViserClient) -> str:
    for _, content in client.texts():
        if "recs-status" in content:
            return html.unescape(TAG.sub("", content))
    return ""


def status_is_error(client: ViserClient) -> bool:
    return any("recs-status-error" in c for _, c in client.texts())


def expected(v0: float, x: float, k: float) -> dict[str, str] | str:
    """What the table must show for these parameters, or the error message."""
    try:
        params = Parameters().updated({"scenario.v0_kmh": v0, "scenario.distance_m": x,
                                       "scenario.k_baseline": k})
    except ValueError as err:
        return str(err)
    table = compare_cases(params)
    if not any(c.feasible for c in table.cases):
        return "No case can be computed"
    # an infeasible case is a row with its reason and no energy
    return {c.name: f"{j_to_kws(c.sim.energy_j):.2f}" if c.feasible else "–"
            for c in table.cases}


def stop_process(proc: subprocess.Popen, sig: int = signal.SIGTERM,
                 timeout: float = 15.0) -> int:
    """Send ``sig`` unless ``proc`` has exited, wait; its exit status (killed if it hangs)."""
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


class Server:
    """One ``python -m app`` on a free loopback port, its log in /tmp (kept after the
    run). The constructor starts it; :meth:`wait_ready` waits for its ready line."""

    def __init__(self, env_extra: dict[str, str], avoid: tuple[int, ...] = ()):
        self.port = free_port()
        while self.port in avoid:  # another server of this run was given it a moment ago
            self.port = free_port()
        self.name = "server"
        self.log_path = Path(f"/tmp/recs-soak-{self.port}.log")
        env = dict(os.environ, **env_extra)
        with self.log_path.open("w") as log:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "app", "--port", str(self.port)],
                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
        self.url = f"ws://127.0.0.1:{self.port}"

    def wait_ready(self, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while "ready at" not in self.log_text():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"{self.name} did not start:\n" + self.log_text())
            time.sleep(0.2)

    def log_text(self) -> str:
        return self.log_path.read_text(errors="replace")

    def errors(self) -> list[str]:
        return [line for line in self.log_text().splitlines()
                if "Traceback" in line or " ERROR " in line or "Exception" in line]

    def stop(self) -> int:
        """SIGTERM, then wait; the exit status (also when it had exited already)."""
        return stop_process(self.proc)


async def open_session(url: str) -> ViserClient:
    client = ViserClient(url)
    await client.__aenter__()
    ok = await client.wait_for(lambda: table_energies(client) is not None, 30)
    if not ok:
        raise RuntimeError("dashboard never arrived")
    return client


async def drive_session(url: str, seconds: float, seed: int, latencies: list, failures: list,
                        ready: asyncio.Barrier | None = None):
    """Change V0, X and k at random for ``seconds``, checking each table against the
    model; appends ``(time sent [s since the epoch], latency [s])`` per verified update.
    With ``ready``, the session waits there once connected (for the others)."""
    rng = random.Random(seed)
    client = await open_session(url)
    v0s, xs, ks = client.find("V0 ["), client.find("X ["), client.find("k (rear share)")
    state = {"v0": 30.0, "x": 27.38, "k": 0.5}
    if ready is not None:
        await ready.wait()
        await asyncio.sleep(rng.uniform(0.0, 0.8))  # not all at once after the barrier
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            state["v0"] = float(rng.randint(15, 60))
            decel = rng.uniform(0.9, 2.2)
            state["x"] = round(max(1.0, (state["v0"] / 3.6) ** 2 / (2 * decel)), 1)
            state["k"] = round(rng.uniform(0, 1), 2)
            want = expected(state["v0"], state["x"], state["k"])
            sent, sent_wall = time.monotonic(), time.time()
            await client.set_value(v0s, state["v0"])
            await client.set_value(xs, state["x"])
            await client.set_value(ks, state["k"])
            if isinstance(want, dict):
                ok = await client.wait_for(lambda w=want: table_energies(client) == w, 10)
                if ok:
                    latencies.append((sent_wall, time.monotonic() - sent))
                else:
                    failures.append(f"session {seed}: table {table_energies(client)} != "
                                    f"model {want} for {state}")
            else:
                # the reason for *these* values must be shown; the table keeps the last valid
                # result, which may be that of an intermediate value (V0 sent before X)
                reason = want.split("Value error, ")[-1][:60]
                ok = await client.wait_for(
                    lambda r=reason: status_is_error(client) and r in status_text(client), 10)
                kept = table_energies(client)
                await asyncio.sleep(0.3)
                if not ok or table_energies(client) != kept:
                    failures.append(f"session {seed}: reason not shown (or table changed) "
                                    f"for infeasible {state}: {reason}")
            await asyncio.sleep(rng.uniform(0.2, 0.8))
    finally:
        await client.__aexit__(None, None, None)


EXPLORE_RUN_HINT = "Run it for the parameters"  # the Drive cycle tab has a "Run" too


def find_exact(client: ViserClient, label: str, hint: str = ""):
    """The component labelled exactly ``label`` whose hint starts with ``hint``."""
    for comp in client.components.values():
        if comp.label == label and str(comp.props.get("hint") or "").startswith(hint):
            return comp
    raise KeyError(f"no component labelled {label!r} with the hint {hint!r}")


def has_explore_tab(client: ViserClient) -> bool:
    try:
        find_exact(client, "Points 1")
        find_exact(client, "Run", EXPLORE_RUN_HINT)
    except KeyError:
        return False
    return True


def explore_state(client: ViserClient) -> tuple[int, str]:
    """(revision of the Explore result drawn, 0 before the first; status text)."""
    rev, status = 0, ""
    for _, content in client.texts():
        if (m := RESULT_REV.search(content)) is not None:
            rev = int(m.group(1))
        elif "recs-explore-status" in content:
            status = html.unescape(TAG.sub("", content))
    return rev, status


class SweepActivity:
    """When sweeps were outstanding (Run pressed, result not yet drawn), in wall-clock
    time, so that live updates and the server's recomputes can be told apart by it."""

    def __init__(self) -> None:
        self.intervals: list[list[float]] = []  # [start, end]; end inf while outstanding

    def begin(self) -> list[float]:
        interval = [time.time(), math.inf]
        self.intervals.append(interval)
        return interval

    def overlaps(self, start: float, end: float) -> bool:
        """Was a sweep outstanding at some moment of ``[start, end]``?"""
        return any(a <= end and start <= b for a, b in self.intervals)


async def sweep_session(url: str, seconds: float, index: int, points: int, window_s: float,
                        ready: asyncio.Barrier, activity: SweepActivity, sweeps: list,
                        failures: list) -> None:
    """Run the Explore tab's default sweep (V0 from 20 to 60 km/h) over ``points``
    points, pressing Run again as soon as the last result is drawn, in every second
    window of ``window_s`` (idle, connected, in the others) from when every session
    has passed ``ready``.

    Appends one dict per sweep drawn to ``sweeps``: ``wait_s`` (Run pressed to "Running"
    shown: the queue), ``run_s`` ("Running" to the result drawn) and ``ahead`` (the
    longest queue shown, 0 if none).
    """
    client = await open_session(url)
    interval = None
    try:
        # the Explore tab comes with the second stage of a new session
        if not await client.wait_for(lambda: has_explore_tab(client), 30):
            raise RuntimeError("the Explore tab never arrived")
        await client.set_value(find_exact(client, "Points 1"), points)
        run = find_exact(client, "Run", EXPLORE_RUN_HINT)
        await ready.wait()
        t0 = time.time()
        end = t0 + seconds
        while time.time() < end:
            window = int((time.time() - t0) // window_s)
            if window % 2 == 0:  # a quiet window: wait for the next sweeping one
                await asyncio.sleep(min(t0 + (window + 1) * window_s, end) - time.time())
                continue
            rev0, _ = explore_state(client)
            seen = {"ahead": 0, "running": None, "error": None}

            def drawn(rev0=rev0, seen=seen) -> bool:  # called after every frame
                rev, status = explore_state(client)
                if (m := QUEUED.search(status)) is not None:
                    seen["ahead"] = max(seen["ahead"], int(m.group(1)))
                if seen["running"] is None and status.startswith("Running the"):
                    seen["running"] = time.monotonic()
                if "exceed" in status or "no valid parameters" in status:
                    seen["error"] = status
                return rev > rev0 or seen["error"] is not None

            pressed = time.monotonic()
            interval = activity.begin()
            await client.click(run)
            ok = await client.wait_for(drawn, 120)
            interval[1], interval = time.time(), None
            if not ok or seen["error"] is not None:
                failures.append(f"sweeper {index}: no result drawn: {seen['error'] or ''}"
                                f"{explore_state(client)[1][:140]}")
                return
            done = time.monotonic()
            running = seen["running"] if seen["running"] is not None else pressed
            sweeps.append({"wait_s": running - pressed, "run_s": done - running,
                           "ahead": seen["ahead"], "index": index})
    finally:
        if interval is not None:  # cancelled by the disconnect
            interval[1] = time.time()
        await client.__aexit__(None, None, None)


def _quantiles_ms(values: list[float]) -> tuple[float, float]:
    """(median, p95) of ``values`` [s] in ms; NaN when empty."""
    if not values:
        return math.nan, math.nan
    ordered = sorted(values)
    return 1e3 * statistics.median(ordered), 1e3 * ordered[int(0.95 * (len(ordered) - 1))]


async def phase_concurrent(url: str, sessions: int, seconds: float, sweepers: int = 0,
                           sweep_points: int = 0, window_s: float = 30.0) -> dict:
    """``sessions - sweepers`` live sessions for ``seconds``, beside ``sweepers``
    sessions that sweep in every second window of ``window_s`` (from the first on:
    quiet, sweeping, quiet, ...)."""
    latencies: list[tuple[float, float]] = []
    failures: list[str] = []
    sweeps: list[dict] = []
    activity = SweepActivity()
    live = sessions - sweepers
    # with sweepers, the measurement (and the windows) start once every session is
    # connected: the recomputes of the connections are left out
    ready = asyncio.Barrier(sessions + 1) if sweepers else None
    start = {"t0": time.time()}

    async def started() -> None:
        await ready.wait()
        start["t0"] = time.time()

    load_before = os.getloadavg()[0]
    tasks = [drive_session(url, seconds, i, latencies, failures, ready) for i in range(live)]
    tasks += [sweep_session(url, seconds, live + j, sweep_points, window_s, ready, activity,
                            sweeps, failures) for j in range(sweepers)]
    await asyncio.gather(*tasks, *([started()] if sweepers else []))
    return {"latencies": latencies, "failures": failures, "sweeps": sweeps,
            "sweepers": sweepers, "activity": activity, "seconds": seconds,
            "t0": start["t0"], "load": (load_before, os.getloadavg()[0])}


LOG_TIME = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d),(\d{3}) .*recompute-to-send "
                      r"([0-9.]+) ms", re.M)


def server_recomputes(server: Server) -> list[tuple[float, float]]:
    """``(end [s since the epoch], duration [s])`` of every recompute the server logged
    (``RECS_LOG_TIMING``; its log times are local wall-clock time to the ms)."""
    import datetime

    out = []
    for stamp, ms, duration in LOG_TIME.findall(server.log_text()):
        end = datetime.datetime.strptime(stamp, "%Y-%m-%d %H:%M:%S").timestamp()
        out.append((end + int(ms) / 1e3, float(duration) / 1e3))
    return out


def report_load(server: Server, res: dict, what: str) -> bool:
    """Print the live sessions' figures of a load phase: all of them, or with sweepers
    split into those while no sweep was outstanding and those while one was. True when
    every update matched the model and the server's p95 met the target in each part."""
    activity: SweepActivity = res["activity"]
    ok = not res["failures"]
    print(f"[load] {what}: {len(res['latencies'])} verified updates, "
          f"{len(res['failures'])} mismatches; machine load average (1 min) "
          f"{res['load'][0]:.1f} -> {res['load'][1]:.1f} on {os.cpu_count()} CPUs")
    recomputes = [(end, d) for end, d in server_recomputes(server) if end >= res["t0"]]
    parts = {"all": lambda a, b: True} if not res["sweepers"] else {
        "no sweep running": lambda a, b: not activity.overlaps(a, b),
        "sweeps running": activity.overlaps}
    for label, keep in parts.items():
        server_ms = [1e3 * d for end, d in recomputes if keep(end - d, end)]
        clients = [lat for sent, lat in res["latencies"] if keep(sent, sent + lat)]
        s_med, s_p95 = _quantiles_ms([ms / 1e3 for ms in server_ms])
        c_med, c_p95 = _quantiles_ms(clients)
        print(f"    {label}: server recompute-to-send over {len(server_ms)} recomputes: "
              f"median {s_med:.0f} ms, p95 {s_p95:.0f} ms (target <= "
              f"{LIVE_TARGET_SERVER_P95_MS:.0f}); seen by the clients over {len(clients)} "
              f"updates (change sent -> matching table received, queueing included): "
              f"median {c_med:.0f} ms, p95 {c_p95:.0f} ms")
        ok &= s_p95 <= LIVE_TARGET_SERVER_P95_MS
    for line in res["failures"][:10]:
        print("   ", line)
    return ok


def report_sweeps(server: Server, res: dict, sweepers: int, points: int) -> bool:
    """Print the sweeps of the phase and the queue as the server logged it; True when
    some sweeps were drawn and the server never ran more than its cap at once."""
    sweeps = res["sweeps"]
    log = server.log_text()
    slots = [(float(wait), int(running), int(limit))
             for wait, running, limit in SLOT_LINE.findall(log)]
    ends = SWEEP_LINE.findall(log)
    limit = slots[0][2] if slots else load_config().max_parallel_sweeps
    most = max((r for _, r, _ in slots), default=0)
    wait_med, wait_p95 = _quantiles_ms([s["wait_s"] for s in sweeps])
    run_med, run_p95 = _quantiles_ms([s["run_s"] for s in sweeps])
    per_sweeper = [sum(s["index"] == i for s in sweeps)
                   for i in sorted({s["index"] for s in sweeps})]
    busy_s = _union_length(res["activity"].intervals)
    print(f"[sweeps] {sweepers} sweepers x {points} points: {len(sweeps)} sweeps drawn "
          f"(per sweeper {per_sweeper}; some sweep outstanding {busy_s:.0f} s of "
          f"{res['seconds']:.0f} s); Run -> running (the queue): median {wait_med:.0f} ms, "
          f"p95 {wait_p95:.0f} ms; running -> drawn: median {run_med:.0f} ms, p95 "
          f"{run_p95:.0f} ms; longest queue shown: "
          f"{max((s['ahead'] for s in sweeps), default=0)} ahead")
    server_waits = sorted(w for w, _, _ in slots)
    print(f"[sweeps] server: {len(slots)} slots taken, at most {most} of "
          f"RECS_MAX_PARALLEL_SWEEPS = {limit} running at once; wait for a slot median "
          f"{statistics.median(server_waits) if server_waits else math.nan:.0f} ms, max "
          f"{max(server_waits, default=math.nan):.0f} ms; "
          f"{sum(e[0] == 'done' for e in ends)} done, "
          f"{sum(e[0] != 'done' for e in ends)} cancelled (their session closed) or failed")
    return bool(sweeps) and most <= limit


def _union_length(intervals) -> float:
    """Length of the union of ``[a, b]`` intervals."""
    total, reach = 0.0, -math.inf
    for a, b in sorted(intervals):
        if b > reach:
            total += b - max(a, reach)
            reach = b
    return total


async def phase_cycles(server: Server, cycles: int, parallel: int = 4) -> dict:
    async def one():
        client = await open_session(server.url)
        await client.__aexit__(None, None, None)

    async def run(n):
        for start in range(0, n, parallel):
            await asyncio.gather(*(one() for _ in range(min(parallel, n - start))))

    # warm-up to the steady state: allocator pools, caches, viser's thread pool (which
    # grows to its size over the first hundred or so sessions)
    await run(100)
    await asyncio.sleep(8)  # as at the end: disconnects finished, heap trimmed
    start = rss_kib(server.proc.pid)
    t = time.monotonic()
    await run(cycles)
    elapsed = time.monotonic() - t
    await asyncio.sleep(8)  # let disconnects finish and the server trim its heap
    end = rss_kib(server.proc.pid)
    return {"cycles": cycles, "rss_start_mib": start / 1024, "rss_end_mib": end / 1024,
            "growth_percent": 100 * (end / start - 1), "seconds": elapsed}


async def upload(client: ViserClient, button, name: str, payload: bytes, parts: int = 1):
    transfer = str(uuid.uuid4())
    await client.send({"type": "FileTransferStartUpload", "source_component_uuid": button.uuid,
                       "transfer_uuid": transfer, "filename": name,
                       "mime_type": "application/json", "part_count": parts,
                       "size_bytes": len(payload)})
    size = math.ceil(len(payload) / parts) if parts else 0
    for i in range(parts):
        await client.send({"type": "FileTransferPart", "source_component_uuid": button.uuid,
                           "transfer_uuid": transfer, "part_index": i,
                           "content": payload[i * size:(i + 1) * size]})


async def phase_bad_input(server: Server) -> dict:
    victim = await open_session(server.url)
    bystander = await open_session(server.url)
    bystander_table = table_energies(bystander)
    results: list[tuple[str, bool, str]] = []

    valid_speeds = itertools.cycle([31.0, 32.0, 33.0, 34.0])

    async def expect_error(label: str, action, widget=None, valid=None) -> None:
        """Do ``action``; an error must be shown and the table kept. Then put ``widget``
        back to ``valid`` (or change V0) and check that the session computes again."""
        base = table_energies(victim)
        before = status_text(victim)  # the ok status of the last valid change
        await action()
        shown = await victim.wait_for(
            lambda: status_is_error(victim) and status_text(victim) != before, 5)
        kept = table_energies(victim) == base
        results.append((label, shown and kept, status_text(victim)[:140]))
        value = next(valid_speeds)  # always a change, so the session must recompute
        if widget is not None:
            await victim.set_value(widget, valid)
        await victim.set_value(victim.find("V0 ["), value)
        want = expected(value, 27.38, 0.5)
        if not await victim.wait_for(lambda: table_energies(victim) == want
                                     and not status_is_error(victim), 10):
            results.append((label + " (session usable afterwards)", False,
                            status_text(victim)[:140]))

    v0 = victim.find("V0 [")
    r_front = victim.find("R [")
    bad_values = [("V0 = 500 (out of range)", 500.0), ("V0 = -3", -3.0), ("V0 = NaN", math.nan),
                  ("V0 = +inf", math.inf), ("V0 = -inf", -math.inf), ("V0 = 1e308", 1e308),
                  ("V0 = 'fast' (str)", "fast"), ("V0 = None", None), ("V0 = [1, 2]", [1, 2]),
                  ("V0 = {} (dict)", {"a": 1}), ("V0 = true (bool)", True)]
    for label, value in bad_values:
        await expect_error(label, lambda value=value: victim.set_value(v0, value), v0, 30.0)
    for label, value in [("R = 0", 0.0), ("R = NaN", math.nan), ("R = -1e300", -1e300),
                         ("R = 'x'", "x")]:
        await expect_error(label, lambda value=value: victim.set_value(r_front, value),
                           r_front, 0.5772)
    button = victim.find("Import parameters")
    too_big = json.dumps({"scenario": {"v0_kmh": 30}, "pad": "x" * 300_000}).encode()
    for label, payload in [("upload 300 kB (over the limit)", too_big),
                           ("upload malformed JSON", b"{not json"),
                           ("upload unknown field", b'{"scenario": {"warp": 9}}'),
                           ("upload k = 1.3", b'{"scenario": {"k_baseline": 1.3}}'),
                           ("upload binary garbage", os.urandom(2000)),
                           ("upload JSON list", b"[1, 2, 3]")]:
        await expect_error(label, lambda payload=payload: upload(victim, button, "p.json",
                                                                   payload, parts=2))
    # updates for components that do not exist are ignored without harm
    await victim.send({"type": "GuiUpdateMessage", "uuid": "no-such-widget",
                       "updates": {"value": 1}})
    # a garbage frame: viser drops that one connection; nothing else may notice
    rogue = await open_session(server.url)
    await rogue.send_raw(b"\xc1\x00garbage" * 10)
    await rogue.wait_for(lambda: rogue.closed_reason is not None, 5)
    results.append(("garbage frame closes only that connection",
                    rogue.closed_reason is not None and server.proc.poll() is None,
                    str(rogue.closed_reason)[:140]))
    await rogue.__aexit__(None, None, None)
    # the victim still works, and the bystander never saw any of it
    want = expected(40.0, 27.38, 0.5)
    await victim.set_value(victim.find("V0 ["), 40.0)
    results.append(("victim usable at the end",
                    await victim.wait_for(lambda: table_energies(victim) == want, 10), ""))
    results.append(("bystander unaffected", table_energies(bystander) == bystander_table, ""))
    for c in (victim, bystander):
        await c.__aexit__(None, None, None)
    return {"checks": results, "server_alive": server.proc.poll() is None}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python benchmarks/soak.py")
    parser.add_argument("--sessions", type=int, default=20)
    parser.add_argument("--minutes", type=float, default=3.0)
    parser.add_argument("--cycles", type=int, default=500)
    parser.add_argument("--sweepers", type=int, default=0, metavar="M",
                        help="of the --sessions, M run Explore sweeps (one after another, "
                        "in every second --sweep-window) instead of changing the sliders")
    parser.add_argument("--sweep-points", type=int, default=200, metavar="P",
                        help="points of each sweep (V0 from 20 to 60 km/h; default 200, "
                        "a few seconds of both cores)")
    parser.add_argument("--sweep-window", type=float, default=30.0, metavar="S",
                        help="the sweepers sweep in every second window of S seconds (the "
                        "first is quiet), so that the live latency with and without sweeps "
                        "is measured interleaved, under the same load from elsewhere")
    parser.add_argument("--skip", nargs="*", default=[], choices=["load", "cycles", "bad"])
    args = parser.parse_args(argv)
    if not 0 <= args.sweepers < args.sessions:
        parser.error("--sweepers: from 0 to one less than --sessions")

    server = Server({"RECS_MAX_SESSIONS": str(max(50, args.sessions + 10)),
                     "RECS_LOG_TIMING": "1"})
    ok = True
    seconds = 60 * args.minutes
    try:
        server.wait_ready()
        if "load" not in args.skip:
            res = asyncio.run(phase_concurrent(server.url, args.sessions, seconds,
                                               args.sweepers, args.sweep_points,
                                               args.sweep_window))
            what = f"{args.sessions} sessions x {args.minutes:g} min"
            if args.sweepers:
                what = (f"{args.sessions - args.sweepers} live sessions + {args.sweepers} "
                        f"sweepers (sweeping every second {args.sweep_window:g} s window) "
                        f"x {args.minutes:g} min")
            ok &= report_load(server, res, what)
            if args.sweepers:
                ok &= report_sweeps(server, res, args.sweepers, args.sweep_points)
        if "cycles" not in args.skip:
            res = asyncio.run(phase_cycles(server, args.cycles))
            print(f"[cycles] {res['cycles']} connect/disconnect cycles in {res['seconds']:.0f} s: "
                  f"RSS {res['rss_start_mib']:.0f} MiB -> {res['rss_end_mib']:.0f} MiB "
                  f"({res['growth_percent']:+.1f} %)")
            ok &= res["growth_percent"] <= 10
        if "bad" not in args.skip:
            res = asyncio.run(phase_bad_input(server))
            for label, passed, shown in res["checks"]:
                print(f"[bad] {'ok  ' if passed else 'FAIL'} {label}: {shown}")
            ok &= all(p for _, p, _ in res["checks"]) and res["server_alive"]
        errors = server.errors()
        print(f"[log] {len(errors)} error lines in the server log ({server.log_path})")
        for line in errors[:10]:
            print("   ", line)
        ok &= not errors
    finally:
        code = server.stop()
        print(f"[stop] server exit status {code} after SIGTERM")
        ok &= code == 0
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
