"""Benchmark of the drive-cycle evaluation: ``python benchmarks/cycles.py``.

Prints, per shipped cycle, the median wall-clock time of ``evaluate_cycle`` (all three
strategies: exact energies as driven, every phase optimised and checked against the motor
envelope, the 0.1 s per-sample output), warm, and its number of phases and grid points.
The machine is shared; read the medians, not single runs.
"""

from __future__ import annotations

import argparse
import statistics
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--quick", action="store_true",
                        help="the smoke test of the benchmarks: one timed run per cycle")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeat = 1
    from recs_model import Parameters
    from recs_model.cycles import cycle_names, evaluate_cycle, load_cycle

    params = Parameters()
    for name in cycle_names():
        cycle = load_cycle(name)
        result = evaluate_cycle(params, cycle)
        times = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            evaluate_cycle(params, cycle)
            times.append(time.perf_counter() - start)
        print(f"{name:13s} {cycle.duration_s:6.0f} s  {len(result.phases):4d} phases  "
              f"{len(result.time_s):6d} samples  median {1000 * statistics.median(times):6.1f} ms"
              f"  min {1000 * min(times):6.1f} ms  max {1000 * max(times):6.1f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
