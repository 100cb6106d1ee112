"""Benchmark of the closed-loop simulation: ``python benchmarks/model.py``.

Prints, in one run on this machine: the median time of ``compare_cases(Parameters())``
(parameters to table, compiled path, warm; and after a pause of 0.2 s before each call,
as between a person's inputs, where the machine has idled and its caches gone cold),
the same with the Radau reference, their
ratio, the largest relative difference in energy and distance over a grid of scenarios
at the edges of the slider ranges, the first-call time cold and with the on-disk
compilation cache (each in a fresh interpreter), and the time of a 1,000-run sweep.
Timings are wall-clock medians; the machine is shared, so read ratios first.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

_FIRST_CALL = """
import time
t = time.perf_counter()
from recs_model import Parameters, compare_cases
t_import = time.perf_counter()
compare_cases(Parameters())
print(t_import - t, time.perf_counter() - t_import)
"""


def _median_s(fn, repeat: int, pause_s: float = 0.0) -> float:
    times = []
    for _ in range(repeat):
        if pause_s:
            time.sleep(pause_s)
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def first_call_s(cache_dir: str) -> tuple[float, float]:
    """(import, first ``compare_cases``) in a fresh interpreter using ``cache_dir`` [s]."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,
                         capture_output=True, text=True).stdout
    t_import, t_call = out.strip().splitlines()[-1].split()
    return float(t_import), float(t_call)


def _user_cache() -> str:
    """numba's cache folder of this user (recs_model.cache), where the model is warm."""
    from recs_model.cache import numba_cache_dir

    return str(numba_cache_dir())


def edge_scenarios():
    """Scenarios at the edges of the dashboard's ranges (name, Parameters)."""
    from recs_model import Parameters
    from recs_model.params import TIRE_PRESETS

    base = Parameters()
    yield "default", base
    yield "V0 5 km/h, X 1 m", base.updated({"scenario.v0_kmh": 5.0, "scenario.distance_m": 1.0})
    yield "V0 120 km/h, X 437 m, t1(3) 20 s", base.updated({
        "scenario.v0_kmh": 120.0, "scenario.distance_m": 437.0,
        "scenario.t1_trajectory3_s": 20.0})
    yield "X just feasible (11.6 m)", base.updated({"scenario.distance_m": 11.6})
    yield "X 5x default, t1(3) 12 s", base.updated({"scenario.distance_m": 136.9,
                                                    "scenario.t1_trajectory3_s": 12.0})
    yield "k = 0", base.updated({"scenario.k_baseline": 0.0})
    yield "k = 1", base.updated({"scenario.k_baseline": 1.0})
    for tire in ("wet", "snow"):
        yield f"{tire} tires", base.updated(
            {f"tire.{k}": v for k, v in TIRE_PRESETS[tire].items()}
            | ({"scenario.distance_m": 40.0} if tire == "snow" else {}))


def accuracy(verbose: bool = True, scenarios: int | None = None):
    """Largest relative energy and distance differences, fast path against Radau (over
    the first ``scenarios`` of :func:`edge_scenarios`, all by default)."""
    import itertools

    from recs_model import compare_cases

    worst_e = worst_x = 0.0
    for name, params in itertools.islice(edge_scenarios(), scenarios):
        fast = compare_cases(params)
        ref = compare_cases(params, reference=True)
        de = max(abs(f.sim.energy_j / r.sim.energy_j - 1)
                 for f, r in zip(fast.cases, ref.cases, strict=True))
        dx = max(abs(f.sim.distance_m / r.sim.distance_m - 1)
                 for f, r in zip(fast.cases, ref.cases, strict=True))
        worst_e, worst_x = max(worst_e, de), max(worst_x, dx)
        if verbose:
            print(f"  {name:<34} energy {100 * de:.4f} %   distance {100 * dx:.5f} %")
    return worst_e, worst_x


def sweep_runs(n: int, seed: int = 0):
    """``n`` random (params, trajectory, k) runs: V0 10-60 km/h, X around 1.3 m/s², k."""
    from recs_model import Parameters, plan_cases

    rng = np.random.default_rng(seed)
    base = Parameters()
    runs = []
    while len(runs) < n:
        v0 = rng.uniform(10, 60)
        decel = rng.uniform(0.8, 2.0)
        x = (v0 / 3.6) ** 2 / (2 * decel)
        try:
            params = base.updated({"scenario.v0_kmh": v0, "scenario.distance_m": x,
                                   "scenario.k_baseline": rng.uniform(0, 1)})
        except ValueError:
            continue
        runs.extend((params, pc.trajectory, pc.k) for pc in plan_cases(params)
                    if pc.feasible)
    return runs[:n]


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(prog="python benchmarks/model.py")
    parser.add_argument("--repeat", type=int, default=50)
    parser.add_argument("--ref-repeat", type=int, default=3)
    parser.add_argument("--sweep", type=int, default=1000)
    parser.add_argument("--quick", action="store_true",
                        help="the smoke test of the benchmarks: 5 runs, 1 reference run, the "
                        "default scenario's accuracy, the cached first call only (no cold "
                        "compile), a 50-run sweep")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeat, args.ref_repeat, args.sweep = 5, 1, 50

    from recs_model import Parameters, compare_cases, simulate_final_states

    with tempfile.TemporaryDirectory() as cache:
        if args.quick:  # the user's own cache, warm: no compile
            cold, cached = None, first_call_s(_user_cache())
        else:
            cold = first_call_s(cache)
            cached = first_call_s(cache)
    compare_cases(Parameters())
    fast = _median_s(lambda: compare_cases(Parameters()), args.repeat)
    ref = _median_s(lambda: compare_cases(Parameters(), reference=True), args.ref_repeat)
    print(f"compare_cases(Parameters()), compiled, warm: median {1e3 * fast:.2f} ms "
          f"({args.repeat} runs)")
    paused = _median_s(lambda: compare_cases(Parameters()), args.repeat, pause_s=0.2)
    print(f"same, each call after a pause of 0.2 s: median {1e3 * paused:.2f} ms "
          f"(x{paused / fast:.2f} of warm)")
    print(f"same with the Radau reference (rtol 1e-9):  median {1e3 * ref:.1f} ms "
          f"({args.ref_repeat} runs)")
    print(f"speed-up: {ref / fast:.0f}x")
    print("fast path against the reference, all six cases per scenario:")
    de, dx = accuracy(scenarios=1 if args.quick else None)
    print(f"largest relative difference: energy {100 * de:.4f} %, distance {100 * dx:.5f} %")
    if cold is None:
        print("first call, empty cache:         not measured (--quick)")
    else:
        print(f"first call, empty cache:         {cold[1]:.2f} s compile + run "
              f"(+ {cold[0]:.2f} s import)")
    print(f"first call with the on-disk cache: {cached[1]:.2f} s load + run "
          f"(+ {cached[0]:.2f} s import)")
    runs = sweep_runs(args.sweep)
    simulate_final_states(runs[:2])
    t = time.perf_counter()
    simulate_final_states(runs)
    t_sweep = time.perf_counter() - t
    t = time.perf_counter()
    sweep_runs(args.sweep, seed=1)
    t_build = time.perf_counter() - t
    print(f"{args.sweep}-run sweep (simulate_final_states, 2 threads): {t_sweep:.2f} s "
          f"simulation, plus {t_build:.2f} s building and validating the parameters")
    return 0


if __name__ == "__main__":
    sys.exit(main())
