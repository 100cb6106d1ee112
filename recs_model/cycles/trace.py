"""Drive cycles as speed traces: the shipped ones and a user's CSV, parsed and checked.

A trace is linear between its samples. :func:`load_cycle` reads a shipped cycle (files in
``assets/cycles``, see its README for the sources), :func:`parse_trace` and
:func:`load_trace` a user's CSV, every problem as one line naming the row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..units import KMH_PER_MPS

MAX_TRACE_BYTES = 2_000_000
"""Largest trace file accepted [bytes]."""

MAX_TRACE_ROWS = 100_000
"""Most data rows accepted in a trace."""

MAX_TRACE_DURATION_S = 10_800.0
"""Longest trace accepted [s] (3 h; the shipped cycles last 600–1800 s). The cost of a
cycle grows with its duration, not its size: two rows 10⁶ s apart would take gigabytes."""

_CYCLES: dict[str, tuple[str, str]] = {
    "wltc_class3b": ("WLTC class 3b", "wltc_class3b.csv"),
    "udds": ("EPA UDDS", "udds.csv"),
    "hwfet": ("EPA HWFET", "hwfet.csv"),
    "us06": ("EPA US06", "us06.csv"),
    "nedc": ("NEDC", "nedc.csv"),
}
_ALIASES = {"wltc": "wltc_class3b"}

# --------------------------------------------------------------------------------------
# traces


@dataclass(frozen=True)
class DriveCycle:
    """A speed trace, linear between its samples.

    Attributes
    ----------
    name : str
        Short name (``"udds"``, or the file's stem for a trace).
    time_s : ndarray
        Sample times [s], strictly increasing (read-only).
    speed_mps : ndarray
        Speeds [m/s], finite and ≥ 0 (read-only).
    source : str
        Where the trace came from (shipped file, or the path given).
    grade_percent : ndarray or None
        Road grade at each sample, rise over run [%] (> 0 uphill), linear in between; None:
        the flat road (or ``road.grade_percent``), the shipped cycles.
    """

    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray
    source: str = ""
    grade_percent: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.array(self.time_s, dtype=float)
        v = np.array(self.speed_mps, dtype=float)
        if t.ndim != 1 or t.shape != v.shape or len(t) < 2:
            raise ValueError(f"cycle {self.name}: time and speed must be 1-D, of equal length "
                             "and at least two samples")
        if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0.0)):
            raise ValueError(f"cycle {self.name}: time must be finite and strictly increasing")
        if not (np.all(np.isfinite(v)) and np.all(v >= 0.0)):
            raise ValueError(f"cycle {self.name}: speeds must be finite and ≥ 0")
        t.flags.writeable = False
        v.flags.writeable = False
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "speed_mps", v)
        if self.grade_percent is not None:
            g = np.array(self.grade_percent, dtype=float)
            if g.shape != t.shape or not np.all(np.abs(g) <= MAX_GRADE_PERCENT):
                raise ValueError(f"cycle {self.name}: grade_percent must have one value per "
                                 f"sample, each within ±{MAX_GRADE_PERCENT:g} %")
            g.flags.writeable = False
            object.__setattr__(self, "grade_percent", g)

    def substeps(self, step_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                               np.ndarray]:
        """Every interval cut into equal sub-steps of at most ``step_s`` [s].

        Returns
        -------
        iv, j, counts, offsets : ndarray of int
            Per sub-step its interval and its index within it; per interval its number of
            sub-steps (≥ 1) and the index of its first sub-step (one more at the end).
        """
        counts = np.maximum(1, np.ceil(np.diff(self.time_s) / step_s - 1e-9).astype(int))
        iv = np.repeat(np.arange(len(counts)), counts)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        return iv, np.arange(len(iv)) - offsets[iv], counts, offsets

    @property
    def duration_s(self) -> float:
        """Last minus first sample time [s]."""
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def distance_m(self) -> float:
        """Distance [m], exact for the piecewise-linear speed (trapezoid rule)."""
        return float(np.sum(0.5 * (self.speed_mps[1:] + self.speed_mps[:-1])
                            * np.diff(self.time_s)))

    @property
    def max_speed_mps(self) -> float:
        """Top speed [m/s]."""
        return float(np.max(self.speed_mps))

    @property
    def title(self) -> str:
        """Display name: ``"WLTC class 3b"`` for a shipped cycle, else the name."""
        entry = _CYCLES.get(self.name)
        return entry[0] if entry is not None else self.name


MAX_GRADE_PERCENT = 30.0
"""Steepest grade a trace may give [%] (the range of ``road.grade_percent``)."""


def cycle_names() -> tuple[str, ...]:
    """Names of the shipped cycles (``wltc`` is an alias of ``wltc_class3b``)."""
    return tuple(_CYCLES)


def _float(text: str, what: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{where}: {what} {text.strip()[:20]!r} is not a number") from None


def parse_trace(text: str, source: str = "trace", name: str | None = None) -> DriveCycle:
    """A :class:`DriveCycle` from CSV text.

    The first non-blank line is the header; it names ``time_s`` and one of
    ``speed_kmh`` and ``speed_mps``, and optionally ``grade_percent`` (the road's grade
    at each sample, rise over run in %, within ±30 %); other columns are ignored. Every
    further non-blank line is a data row.

    Parameters
    ----------
    text : str
        The CSV.
    source : str
        Named in the messages and kept as :attr:`DriveCycle.source`.
    name : str, optional
        The cycle's name; default the stem of ``source``.

    Raises
    ------
    ValueError
        One line naming the source, the row (1-based data row with its line, or
        ``header``) and the problem: more than :data:`MAX_TRACE_BYTES` or
        :data:`MAX_TRACE_ROWS`, a missing column, fewer than two rows, a cell that is not
        a number, a time not after the previous one, a speed that is negative or not
        finite.
    """
    size = len(text.encode("utf-8")) if len(text) * 4 > MAX_TRACE_BYTES else len(text)
    if size > MAX_TRACE_BYTES:
        raise ValueError(f"{source}: {size / 1e6:.1f} MB, larger than the "
                         f"{MAX_TRACE_BYTES / 1e6:g} MB limit")
    lines = text.lstrip("\ufeff").splitlines()
    numbered = [(i + 1, line) for i, line in enumerate(lines) if line.strip()]
    if not numbered:
        raise ValueError(f"{source}: header: the file is empty")
    header_line, header = numbered[0]
    names = [cell.strip().lower() for cell in header.split(",")]
    if "time_s" not in names:
        raise ValueError(f"{source}: header (line {header_line}): no time_s column "
                         f"(found {', '.join(names)[:80]})")
    speeds = [n for n in ("speed_kmh", "speed_mps") if n in names]
    if len(speeds) != 1:
        problem = "both speed_kmh and speed_mps" if speeds else "no speed_kmh or speed_mps"
        raise ValueError(f"{source}: header (line {header_line}): {problem} column")
    it, iv = names.index("time_s"), names.index(speeds[0])
    ig = names.index("grade_percent") if "grade_percent" in names else None
    scale = 1.0 / KMH_PER_MPS if speeds[0] == "speed_kmh" else 1.0
    rows = numbered[1:]
    if len(rows) > MAX_TRACE_ROWS:
        raise ValueError(f"{source}: row {MAX_TRACE_ROWS + 1} (line "
                         f"{rows[MAX_TRACE_ROWS][0]}): more than {MAX_TRACE_ROWS} data rows")
    if len(rows) < 2:
        raise ValueError(f"{source}: row {len(rows) + 1}: at least two data rows are needed, "
                         f"found {len(rows)}")
    need = max(it, iv, -1 if ig is None else ig) + 1
    times = np.empty(len(rows))
    speed = np.empty(len(rows))
    grade = None if ig is None else np.empty(len(rows))
    previous = -math.inf
    for n, (line_no, line) in enumerate(rows):
        where = f"{source}: row {n + 1} (line {line_no})"
        cells = line.split(",")
        if len(cells) < need:
            raise ValueError(f"{where}: {len(cells)} columns, the header has {len(names)}")
        t = _float(cells[it], "time_s", where)
        v = _float(cells[iv], speeds[0], where)
        if not math.isfinite(t):
            raise ValueError(f"{where}: time_s {t} is not finite")
        if t <= previous:
            raise ValueError(f"{where}: time_s {t:g} s is not after the previous row's "
                             f"{previous:g} s")
        if not math.isfinite(v):
            raise ValueError(f"{where}: {speeds[0]} {v} is not finite")
        if v < 0.0:
            raise ValueError(f"{where}: {speeds[0]} {v:g} is negative")
        if grade is not None:
            g = _float(cells[ig], "grade_percent", where)
            if not abs(g) <= MAX_GRADE_PERCENT:
                raise ValueError(f"{where}: grade_percent {g:g} is outside ±"
                                 f"{MAX_GRADE_PERCENT:g} %")
            grade[n] = g
        times[n], speed[n], previous = t, v * scale, t
    if times[-1] - times[0] > MAX_TRACE_DURATION_S:
        raise ValueError(f"{source}: row {len(rows)} (line {rows[-1][0]}): the trace lasts "
                         f"{times[-1] - times[0]:.6g} s, longer than the "
                         f"{MAX_TRACE_DURATION_S:g} s limit")
    if name is None:
        name = Path(source).stem or "trace"
    return DriveCycle(name=name, time_s=times, speed_mps=speed, source=source,
                      grade_percent=grade)


def load_trace(path) -> DriveCycle:
    """Read a trace file (see :func:`parse_trace`; the same one-line ValueErrors, and one
    for a file that cannot be read, is too big or is not UTF-8)."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_TRACE_BYTES:
            raise ValueError(f"{p}: {size / 1e6:.1f} MB, larger than the "
                             f"{MAX_TRACE_BYTES / 1e6:g} MB limit")
        data = p.read_bytes()
    except OSError as err:
        raise ValueError(f"{p}: cannot read ({err.strerror})") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{p}: header: not UTF-8 text (byte {err.start})") from None
    return parse_trace(text, source=str(p))


def load_cycle(name: str) -> DriveCycle:
    """One of the shipped cycles: ``wltc`` (= ``wltc_class3b``), ``udds``, ``hwfet``,
    ``us06``, ``nedc`` (files in ``assets/cycles``, see its README for the sources).

    Raises
    ------
    ValueError
        For an unknown name, naming the known ones.
    """
    from importlib import resources

    key = _ALIASES.get(name.strip().lower(), name.strip().lower())
    if key not in _CYCLES:
        known = ", ".join([*_CYCLES, *(f"{a} (= {t})" for a, t in _ALIASES.items())])
        raise ValueError(f"cycle {name!r}: no such cycle; known: {known}")
    resource = resources.files("assets").joinpath("cycles", _CYCLES[key][1])
    return parse_trace(resource.read_text(encoding="utf-8"),
                       source=f"assets/cycles/{_CYCLES[key][1]}", name=key)
