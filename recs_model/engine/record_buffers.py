"""Record buffers of the simulation, handed out again once nothing uses them.

A live recompute records ~9,000 rows of time, states and outputs (~2.4 MB). Freshly
mapped memory costs its page faults and the kernel's zeroing, ~0.5 ms a recompute here,
a sixth of ``compare_cases``; and the dashboard's server maps every block over 128 KiB
on its own (:mod:`app.memory`) so that its RSS stays flat over many sessions. Instead,
this module keeps the last few buffers it handed out and lends one again as soon as no
array refers to it any more: every series of a :class:`~recs_model.engine.runner.SimResult`
is a view of its buffer, and a view holds a reference to the array it views, so a buffer
with no reference but this module's is one whose results are all gone. (CPython's
reference counts tell; the package runs on CPython only.)
"""

from __future__ import annotations

import sys
import threading

import numpy as np

KEEP = 8
"""Buffers kept for lending again: about the recomputes in flight at once, plus some."""
LARGEST = 4 * 1024 * 1024
"""Elements (32 MiB) above which a buffer is not kept: a drive cycle's run, rare and
large, is not worth holding on to."""
SLACK = 2.0
"""A kept buffer is lent for a request of at least 1/SLACK of its size, so that a small
result does not pin a large block."""

_lock = threading.Lock()
_kept: list[np.ndarray] = []
# references to a kept buffer while it is looked at: the list's, the loop variable's and
# getrefcount's own argument
_IDLE_REFS = 3


def take(size: int) -> np.ndarray:
    """A float64 array of ``size`` elements (contents undefined): a kept one that nothing
    refers to any more, or a new one, which is kept in place of the oldest (unless it
    is larger than :data:`LARGEST`).

    Parameters
    ----------
    size : int
        Elements wanted.

    Returns
    -------
    ndarray
        Exactly ``size`` elements: a view of the buffer when it is larger. Results must
        hold on to views of it (slices, reshapes), never to raw pointers.
    """
    if size > LARGEST:
        return np.empty(size)
    with _lock:
        for buf in _kept:
            if size <= buf.size <= SLACK * size and sys.getrefcount(buf) == _IDLE_REFS:
                return buf[:size]
        buf = np.empty(size)
        _kept.append(buf)
        if len(_kept) > KEEP:
            del _kept[0]
        return buf


def clear() -> None:
    """Forget every kept buffer (their memory goes once their results do)."""
    with _lock:
        _kept.clear()
