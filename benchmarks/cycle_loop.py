"""Benchmark of the closed loop over a drive cycle: ``python benchmarks/cycle_loop.py``.

Prints, for one cycle (default WLTC class 3b, 1800 s):

- the warm wall-clock time of the three strategies' closed-loop runs together
  (``simulate_tabulated``, one kernel call shared out over the threads), of one run
  alone, and of ``evaluate_cycle(..., closed_loop=True)`` against ``closed_loop=False``
  (medians of ``--repeat`` rounds, the four called in turn in each);
- the integrator steps and recorded rows of each run;
- the cold start: the first ``simulate`` in a fresh interpreter with an empty numba cache
  (``NUMBA_CACHE_DIR`` a new temporary directory; median of ``--cold-repeat``), which
  compiles ``integrate_batch``, and the first closed-loop cycle run after it (no second
  compilation: the tabulated reference is the same function);
- whether the closed loop is fast enough for the dashboard (target: under 1 s warm for
  the three strategies).

The machine is shared; read the medians, not single runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

TARGET_S = 1.0
"""Warm time the dashboard can wait for the three closed-loop runs [s]."""

_COLD = """
import time
t = time.perf_counter()
from recs_model import Parameters, plan_cases, simulate
from recs_model.cycles.closed_loop import simulate_cycle
from recs_model.cycles import load_cycle
t_import = time.perf_counter()
c_import = time.process_time()
params = Parameters()
pc = plan_cases(params)[0]
simulate(params, pc.trajectory, pc.k)
t_first = time.perf_counter()
c_first = time.process_time()
simulate_cycle(params, load_cycle({cycle!r}), params.k_opt)
print(t_import - t, t_first - t_import, c_first - c_import, time.perf_counter() - t_first)
"""


def _medians_s(fns: dict, repeat: int) -> dict[str, tuple[float, float, float, float]]:
    """Per label: (median, min, max) wall-clock and median CPU time (all threads) [s] of
    its function, the functions called in turn so that they share the machine's load."""
    times: dict[str, list[float]] = {label: [] for label in fns}
    cpu: dict[str, list[float]] = {label: [] for label in fns}
    for _ in range(repeat):
        for label, fn in fns.items():
            start, start_cpu = time.perf_counter(), time.process_time()
            fn()
            times[label].append(time.perf_counter() - start)
            cpu[label].append(time.process_time() - start_cpu)
    return {label: (statistics.median(t), min(t), max(t), statistics.median(cpu[label]))
            for label, t in times.items()}


def cold_start_s(cycle: str) -> tuple[float, float, float, float]:
    """(import, first ``simulate`` wall and CPU, first closed-loop cycle run after it) [s]
    in a fresh interpreter with an empty numba cache."""
    with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", _COLD.format(cycle=cycle)], env=env,
                             check=True, capture_output=True, text=True).stdout
    t_import, t_first, cpu_first, t_cycle = out.strip().splitlines()[-1].split()
    return float(t_import), float(t_first), float(cpu_first), float(t_cycle)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--cycle", default="wltc")
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--cold-repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true",
                        help="the smoke test of the benchmarks: one warm run of each, no cold "
                        "start (it compiles: about a minute on a loaded machine)")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeat, args.cold_repeat = 1, 0
    from recs_model import Parameters
    from recs_model.cycles import evaluate_cycle, load_cycle
    from recs_model.cycles.closed_loop import DEFAULT_RECORD_STEP_S
    from recs_model.engine.runner import reference_steps, simulate_tabulated, thread_count

    params = Parameters()
    cycle = load_cycle(args.cycle)
    plain = evaluate_cycle(params, cycle)
    runs = [(params, *((plain.time_s, plain.v_optimal_mps) if s.spec.optimise_phases
                       else (cycle.time_s, cycle.speed_mps)), s.k, DEFAULT_RECORD_STEP_S)
            for s in plain.strategies]
    sims = simulate_tabulated(runs)  # warm up (compiles on the first call)
    print(f"{cycle.title}: {cycle.duration_s:g} s, {len(cycle.time_s)} samples; "
          f"dt {params.simulation.dt_s * 1000:g} ms ({params.simulation.hold_dt_s * 1000:g} ms "
          f"at standstill), {thread_count()} threads, {os.cpu_count()} CPUs")
    for s, run, sim in zip(plain.strategies, runs, sims, strict=True):
        steps = int(reference_steps(params, run[1], run[2]).sum())
        print(f"  {s.name:9s} {len(run[1]):6d} reference samples  {steps:7d} steps  "
              f"{len(sim.time_s):6d} rows recorded")
    stats = _medians_s({
        "three closed-loop runs": lambda: simulate_tabulated(runs),
        "one run": lambda: simulate_tabulated(runs[1:2]),
        "evaluate_cycle(closed_loop=True)": lambda: evaluate_cycle(params, cycle,
                                                                   closed_loop=True),
        "evaluate_cycle(closed_loop=False)": lambda: evaluate_cycle(params, cycle)},
        args.repeat)
    for label, (med, lo, hi, cpu) in stats.items():
        print(f"{label:34s} median {1000 * med:7.1f} ms  min {1000 * lo:7.1f}  "
              f"max {1000 * hi:7.1f}  CPU {1000 * cpu:7.1f} ms  ({args.repeat} runs, warm)")
    colds = [cold_start_s(args.cycle) for _ in range(args.cold_repeat)]
    if not colds:
        print("cold start (empty numba cache): not measured (--cold-repeat 0, or --quick)")
    else:
        imports, firsts, cpus, cycles = zip(*colds, strict=True)
        print(f"cold start (empty numba cache, {args.cold_repeat} fresh interpreters): import "
              f"{statistics.median(imports):.2f} s, first simulate (compiles integrate_batch) "
              f"median {statistics.median(firsts):.2f} s [{min(firsts):.2f}–{max(firsts):.2f}]"
              f" wall, {statistics.median(cpus):.2f} s CPU; then the first {args.cycle} closed "
              f"loop {statistics.median(cycles):.2f} s")
    total = stats["evaluate_cycle(closed_loop=True)"][0]
    one = stats["one run"]
    if total < TARGET_S:
        print(f"fast enough for the dashboard: {total:.2f} s < {TARGET_S:g} s warm for the "
              "three strategies")
    else:
        print(f"NOT fast enough for the dashboard: {total:.2f} s, {total - TARGET_S:.2f} s "
              f"over the {TARGET_S:g} s target (one run alone {one[0]:.2f} s: "
              f"{len(runs)} runs on {thread_count()} threads)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
