"""The server's memory allocator, tuned for a long-lived process with many sessions.

Every session receives plotly.js (a 4.6 MB string) and megabyte-sized figure and scene
messages, from dozens of threads. glibc's malloc serves such blocks from ``mmap`` only
while they are larger than its *dynamic* threshold, which rises to the largest block ever
freed (up to 32 MB): after the first session left, every later 4.6 MB block came from the
heaps, which fragment and seldom shrink, and each thread may get a heap of its own. In
the soak's 500 connect/disconnect cycles the server's RSS grew by 32 %. With the
threshold fixed at 128 KiB, large blocks always go back to the system when freed: +2 %.

:func:`tune_malloc` does that (``mallopt(M_MMAP_THRESHOLD, 128 KiB)``, which also stops
the threshold from moving) where the C library is glibc, and nothing elsewhere. The
environment can still override it (``MALLOC_MMAP_THRESHOLD_``), as glibc documents.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os

logger = logging.getLogger(__name__)

M_MMAP_THRESHOLD = -3
"""glibc's ``mallopt`` parameter number of the mmap threshold (malloc.h)."""
MMAP_THRESHOLD_BYTES = 128 * 1024
"""Blocks at least this large are mapped on their own and unmapped when freed."""


def tune_malloc() -> bool:
    """Fix glibc's mmap threshold at :data:`MMAP_THRESHOLD_BYTES`; True if it was set.

    Does nothing (False) on a C library other than glibc, or when the environment sets
    ``MALLOC_MMAP_THRESHOLD_`` itself.
    """
    if "MALLOC_MMAP_THRESHOLD_" in os.environ:
        return False
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    ok = mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1
    if not ok:
        logger.info("mallopt(M_MMAP_THRESHOLD) refused; the allocator keeps its defaults")
    return ok
