"""A per-session worker thread on which the newest submitted value always wins.

viser runs widget callbacks on a thread pool. If each callback recomputed the cases
itself, dragging a slider would queue dozens of recomputes of stale values behind each
other (and run them concurrently on one session's state). Instead the callbacks only
store the latest value in a one-slot mailbox and signal; this worker takes whatever is
newest when it is free, so intermediate values are skipped, never queued.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

logger = logging.getLogger(__name__)

_EMPTY = object()


class LatestWins:
    """Run ``process(value)`` on a dedicated thread for the newest submitted value.

    Parameters
    ----------
    process : callable
        Called with one submitted value at a time, never concurrently. Exceptions are
        logged and swallowed so that one bad value cannot stop the worker.
    min_interval_s : float, optional
        Smallest time between the starts of two calls [s]. Values submitted while
        waiting replace the pending one; the last one is processed once the interval
        has passed, so the final state is never dropped.
    name : str, optional
        Thread name (shows up in logs and debuggers).

    Examples
    --------
    >>> seen = []
    >>> worker = LatestWins(seen.append)
    >>> worker.submit(1)
    >>> worker.wait_idle(1.0)
    True
    >>> worker.stop()
    >>> seen
    [1]
    """

    def __init__(self, process: Callable[[Any], None], *, min_interval_s: float = 0.0,
                 name: str = "recs-worker") -> None:
        self._process = process
        self._min_interval_s = float(min_interval_s)
        self._cond = threading.Condition()
        self._pending: Any = _EMPTY
        self._busy = False
        self._stopping = False
        self._last_start = -math.inf
        self.processed = 0
        """Number of values processed so far (for tests and diagnostics)."""
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, value: Any) -> None:
        """Make ``value`` the next one to process, replacing any not yet started."""
        with self._cond:
            self._pending = value
            self._cond.notify_all()

    def wait_pending(self, timeout: float) -> bool:
        """Block until a new value is pending (True) or ``timeout`` [s] passed (False);
        for the processing callback to pause without holding up a newer value."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._pending is _EMPTY and not self._stopping:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(remaining)
        return True

    def wait_idle(self, timeout: float) -> bool:
        """Block until nothing is pending or running; False if ``timeout`` [s] passed."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._busy or self._pending is not _EMPTY:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self._stopping:
                    return False
                self._cond.wait(remaining)
        return True

    def stop(self, timeout: float = 2.0) -> None:
        """Drop what is pending, let a running call finish, and end the thread."""
        with self._cond:
            self._stopping = True
            self._pending = _EMPTY
            self._cond.notify_all()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def _next_value(self) -> Any:
        """Wait for a value (and for the rate limit); ``_EMPTY`` once stopping."""
        with self._cond:
            while self._pending is _EMPTY and not self._stopping:
                self._cond.wait()
            # Sleep on the condition, not with time.sleep: newer values replace the
            # pending one meanwhile and stop() wakes us at once.
            while not self._stopping:
                wait_s = self._last_start + self._min_interval_s - time.monotonic()
                if wait_s <= 0:
                    break
                self._cond.wait(wait_s)
            if self._stopping:
                return _EMPTY
            value, self._pending = self._pending, _EMPTY
            self._busy = True
            self._last_start = time.monotonic()
            return value

    def _run(self) -> None:
        while True:
            value = self._next_value()
            if value is _EMPTY:
                return
            try:
                self._process(value)
            except Exception:  # the worker must outlive any single bad value
                logger.exception("%s: processing a value failed", self._thread.name)
            finally:
                with self._cond:
                    self._busy = False
                    self.processed += 1
                    self._cond.notify_all()
