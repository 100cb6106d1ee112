"""``compare_cases`` timed in two checkouts side by side, alternating, several rounds.

A restructuring must leave the live recompute's speed where it was; on a shared, noisy
machine only timings taken in turn are comparable::

    git worktree add /tmp/recs-before <old commit>
    python benchmarks/side_by_side.py /tmp/recs-before .        # three rounds

Each round runs, in each checkout in turn and in a fresh interpreter with that
checkout's code, the median of ``--repeat`` warm calls of ``compare_cases(Parameters())``
(after warm-up calls; the numba cache of each checkout is its own). Prints the medians
per round (wall and CPU time) and the ratios of the second checkout's to the first's.
``--quick`` is the smoke test of the benchmarks (one round, few calls). Without
checkouts it times this one twice (``python benchmarks/side_by_side.py --quick``): a
ratio near 1, the machine's noise.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_TIMED = """
import statistics, sys, time
from recs_model import Parameters, compare_cases
params = Parameters()
for _ in range(5):
    compare_cases(params)
times, cpu = [], []
for _ in range({repeat}):
    t, c = time.perf_counter(), time.process_time()
    compare_cases(params)
    times.append(time.perf_counter() - t)
    cpu.append(time.process_time() - c)
print(statistics.median(times), statistics.median(cpu))
"""


def median_ms(repo: Path, repeat: int) -> tuple[float, float]:
    """Median warm ``compare_cases`` with the code of ``repo``: wall and CPU time (every
    thread of the process; on a machine busy with other work the steadier figure) [ms]."""
    out = subprocess.run([sys.executable, "-c", _TIMED.format(repeat=repeat)], cwd=repo,
                         check=True, capture_output=True, text=True).stdout
    wall, cpu = out.strip().splitlines()[-1].split()
    return 1e3 * float(wall), 1e3 * float(cpu)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path, nargs="?", default=REPO,
                    help="the first checkout (default: this one)")
    ap.add_argument("after", type=Path, nargs="?", default=REPO,
                    help="the second checkout (default: this one; the same checkout twice "
                    "measures the noise of the machine)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument("--quick", action="store_true", help="one round of 10 calls")
    args = ap.parse_args(argv)
    rounds, repeat = (1, 10) if args.quick else (args.rounds, args.repeat)
    ratios, cpu_ratios = [], []
    for i in range(rounds):
        (a, a_cpu), (b, b_cpu) = median_ms(args.before, repeat), median_ms(args.after, repeat)
        ratios.append(b / a)
        cpu_ratios.append(b_cpu / a_cpu)
        print(f"round {i + 1}: before {a:.2f} ms ({a_cpu:.2f} ms CPU), after {b:.2f} ms "
              f"({b_cpu:.2f} ms CPU), ratio {b / a:.3f} (CPU {b_cpu / a_cpu:.3f})")
    print(f"median ratio after/before: {statistics.median(ratios):.3f} wall, "
          f"{statistics.median(cpu_ratios):.3f} CPU, over {rounds} rounds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
