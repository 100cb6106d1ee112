"""The server's ``RECS_LOG_TIMING`` lines read back, for ``latency.py`` and ``soak.py``.

``app.session`` logs every update as "recompute-to-send T ms (compute C ms)", after the
time stamp of ``app.server``'s log format (local wall-clock time, to the ms).
"""

from __future__ import annotations

import datetime
import re

RECOMPUTE_LINE = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d),(\d{3}) .*recompute-to-send "
                            r"([0-9.]+) ms \(compute ([0-9.]+) ms\)", re.M)


def recomputes(log_text: str) -> list[tuple[float, float, float]]:
    """``(logged at [s since the epoch], recompute-to-send [ms], compare_cases [ms])`` of
    every update in ``log_text``, in order."""
    out = []
    for stamp, ms, total, compute in RECOMPUTE_LINE.findall(log_text):
        logged = datetime.datetime.strptime(stamp, "%Y-%m-%d %H:%M:%S").timestamp()
        out.append((logged + int(ms) / 1e3, float(total), float(compute)))
    return out
