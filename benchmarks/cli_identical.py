"""The CLI's outputs, recorded from one checkout and compared byte for byte with another's.

A restructuring that must not change any result is checked by recording these outputs at
the commit before it and comparing them with the commit after::

    git worktree add /tmp/recs-before <old commit>
    python benchmarks/cli_identical.py --repo /tmp/recs-before --record /tmp/cli-before
    python benchmarks/cli_identical.py --compare /tmp/cli-before      # this checkout

Each command runs as ``app.cli.main`` in a fresh interpreter with the checkout as working
directory, so the checkout's own code answers (whatever is installed). ``--quick`` runs
the two fastest commands only (the smoke test of the benchmarks). With one checkout,
``--twice`` records it twice and compares the two (``python benchmarks/cli_identical.py
--twice --quick``).
"""

from __future__ import annotations

import argparse
import difflib
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

HUNDRED_IN_70 = ["--set", "scenario.v0_kmh=100", "--set", "scenario.distance_m=70"]

COMMANDS: dict[str, list[str]] = {
    "cases.json": ["cases", "--format", "json"],
    "cases.csv": ["cases", "--format", "csv"],
    "cases_100_70.json": ["cases", *HUNDRED_IN_70, "--format", "json"],
    "cases_100_70.csv": ["cases", *HUNDRED_IN_70, "--format", "csv"],
    "cases_optimum.json": ["cases", "--optimum", "--format", "json"],
    "cases_optimum.csv": ["cases", "--optimum", "--format", "csv"],
    "sweep_v0.csv": ["sweep", "scenario.v0_kmh=20:60:5", "--format", "csv"],
    "study_k.csv": ["study", "k", "--format", "csv"],
    "cycle_udds.json": ["cycle", "udds", "--format", "json"],
}
QUICK = ("cases.json", "cases.csv")
EXPORT = "export"  # a directory of files: recs export --out DIR


_MAIN = "import sys; from app.cli import main; sys.exit(main(sys.argv[1:]))"


def run(repo: Path, args: list[str], quiet_stderr: bool = True) -> bytes:
    """The standard output of ``recs ARGS`` run from ``repo``'s own code."""
    done = subprocess.run([sys.executable, "-c", _MAIN, *args], cwd=repo, check=True,
                          stdout=subprocess.PIPE,
                          stderr=subprocess.DEVNULL if quiet_stderr else None)
    return done.stdout


def record(repo: Path, out: Path, quick: bool) -> list[str]:
    """Write every command's output into ``out`` (the export's files under ``export/``)."""
    out.mkdir(parents=True, exist_ok=True)
    names = []
    for name, args in COMMANDS.items():
        if quick and name not in QUICK:
            continue
        (out / name).write_bytes(run(repo, args))
        names.append(name)
    if not quick:
        export = out / EXPORT
        export.mkdir(exist_ok=True)
        run(repo, ["export", "--out", str(export)])
        names += [f"{EXPORT}/{p.name}" for p in sorted(export.iterdir())]
    return names


def compare(before: Path, after: Path) -> list[str]:
    """Files that differ (or exist on one side only), each with its first differing lines."""
    problems = []
    a_files = {p.relative_to(before).as_posix() for p in before.rglob("*") if p.is_file()}
    b_files = {p.relative_to(after).as_posix() for p in after.rglob("*") if p.is_file()}
    for name in sorted(a_files ^ b_files):
        problems.append(f"{name}: only in {'before' if name in a_files else 'after'}")
    for name in sorted(a_files & b_files):
        x, y = (before / name).read_bytes(), (after / name).read_bytes()
        if x != y:
            diff = list(difflib.unified_diff(x.decode(errors="replace").splitlines(),
                                             y.decode(errors="replace").splitlines(),
                                             lineterm="", n=0))[:8]
            problems.append(f"{name}: differs\n  " + "\n  ".join(diff))
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repo", type=Path, default=REPO, help="checkout whose code runs")
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--record", type=Path, metavar="DIR", help="write the outputs here")
    group.add_argument("--compare", type=Path, metavar="DIR",
                       help="compare this checkout's outputs with those recorded in DIR")
    group.add_argument("--twice", action="store_true",
                       help="one checkout: record its outputs twice and compare them (they "
                       "must not depend on the run)")
    ap.add_argument("--quick", action="store_true", help="the two fastest commands only")
    args = ap.parse_args(argv)
    if args.record:
        names = record(args.repo, args.record, args.quick)
        print(f"recorded {len(names)} outputs of {args.repo} in {args.record}")
        return 0
    if args.twice:
        with tempfile.TemporaryDirectory() as first, tempfile.TemporaryDirectory() as second:
            names = record(args.repo, Path(first), args.quick)
            record(args.repo, Path(second), args.quick)
            problems = compare(Path(first), Path(second))
        for line in problems:
            print(line)
        print(f"{len(names) - len(problems)} of {len(names)} outputs byte-identical in two runs "
              f"of {args.repo}")
        return 1 if problems else 0
    with tempfile.TemporaryDirectory() as tmp:
        names = record(args.repo, Path(tmp), args.quick)
        if args.quick:  # compare only what was recorded now
            problems = [p for p in compare(args.compare, Path(tmp))
                        if p.split(":")[0] in names and "only in before" not in p]
        else:
            problems = compare(args.compare, Path(tmp))
    for line in problems:
        print(line)
    print(f"{len(names) - len(problems)} of {len(names)} outputs byte-identical")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
