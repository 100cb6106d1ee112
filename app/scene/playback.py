"""Playback of the simulated braking: a clock and the thread that draws its frames.

:class:`PlaybackClock` is plain arithmetic (simulated time from wall time, speed and
duration) so it can be tested without threads. :class:`Player` owns one session's frame
thread: it calls a render function ~25 times a second while playing and sleeps on a
condition while paused, so an idle session costs nothing. :class:`InputHold` and
:func:`app.page.scripts.focus_script` keep the playback from writing into a time box the
user is typing in.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

logger = logging.getLogger(__name__)

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)
"""Playback speeds offered in the dashboard (simulated seconds per wall second)."""
INPUT_HOLD_S = 1.5
"""How long after the user's last keystroke or drag on the time slider the playback
leaves its value alone [s]."""


class InputHold:
    """Whether the user touched a widget within the last ``hold_s`` seconds.

    While playing, the player writes the time into the slider a few times a second,
    and viser's number box shows every write at once: without a hold, a time being
    typed is overwritten after its first digit. Each user edit seeks the player (which
    plays on from there) and :meth:`touch` es the hold; the player skips its writes
    while :attr:`active`.

    Parameters
    ----------
    hold_s : float
        How long a touch holds [s].
    clock : callable
        Monotonic time [s] (``time.monotonic``; a fake one in tests).

    Examples
    --------
    >>> now = [0.0]
    >>> hold = InputHold(1.5, clock=lambda: now[0])
    >>> hold.active
    False
    >>> hold.touch(); now[0] = 1.0; hold.active
    True
    >>> now[0] = 1.6; hold.active
    False
    """

    def __init__(self, hold_s: float = INPUT_HOLD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.hold_s = float(hold_s)
        self._clock = clock
        self._until = -float("inf")

    def touch(self) -> None:
        """The user just edited the widget."""
        self._until = self._clock() + self.hold_s

    @property
    def active(self) -> bool:
        """Whether the last edit is less than ``hold_s`` ago."""
        return self._clock() < self._until


class PlaybackClock:
    """Simulated playback time [s], advanced by wall-clock steps.

    Parameters
    ----------
    duration_s : float
        Length of the playback; the clock stops there (or wraps when ``loop``).

    Examples
    --------
    >>> clock = PlaybackClock(duration_s=4.0)
    >>> clock.play()
    >>> clock.speed = 2.0
    >>> clock.advance(1.5)
    3.0
    >>> clock.advance(1.0), clock.playing
    (4.0, False)
    """

    def __init__(self, duration_s: float = 0.0) -> None:
        self.duration_s = max(0.0, float(duration_s))
        self.time_s = 0.0
        self.speed = 1.0
        self.playing = False
        self.loop = False

    def play(self) -> None:
        """Start; from the beginning if the clock stands at the end."""
        if self.time_s >= self.duration_s:
            self.time_s = 0.0
        self.playing = self.duration_s > 0.0

    def pause(self) -> None:
        """Stop advancing, keeping the time."""
        self.playing = False

    def seek(self, time_s: float) -> None:
        """Jump to ``time_s`` (clamped to the playback)."""
        self.time_s = min(max(0.0, float(time_s)), self.duration_s)

    def set_duration(self, duration_s: float) -> None:
        """Change the length (new results), keeping the time where it still fits."""
        self.duration_s = max(0.0, float(duration_s))
        self.time_s = min(self.time_s, self.duration_s)

    def advance(self, wall_dt_s: float) -> float:
        """Move on by ``wall_dt_s`` of wall time at the current speed; return the time."""
        if not self.playing:
            return self.time_s
        self.time_s += max(0.0, wall_dt_s) * self.speed
        if self.time_s >= self.duration_s:
            if self.loop and self.duration_s > 0.0:
                self.time_s %= self.duration_s
            else:
                self.time_s = self.duration_s
                self.playing = False
        return self.time_s


class Player:
    """One session's frame thread around a :class:`PlaybackClock`.

    Parameters
    ----------
    render : callable
        ``render(time_s, playing)`` draws one frame. Called on the player's thread,
        never concurrently; exceptions are logged and the player keeps running.
    fps : float, optional
        Frames per second while playing.

    Notes
    -----
    Every method is thread-safe: viser callbacks, the recompute worker and the frame
    thread all reach the clock, so it is only touched under the player's condition.
    """

    def __init__(self, render: Callable[[float, bool], None], *, fps: float = 25.0,
                 name: str = "recs-player") -> None:
        self._render = render
        self._frame_s = 1.0 / fps
        self._cond = threading.Condition()
        self._clock = PlaybackClock()
        self._redraw = False
        self._stopping = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    # The accessors below take the lock so a caller never sees a half-updated clock.
    @property
    def time_s(self) -> float:
        """Current playback time [s]."""
        with self._cond:
            return self._clock.time_s

    @property
    def duration_s(self) -> float:
        """Length of the playback [s]."""
        with self._cond:
            return self._clock.duration_s

    @property
    def playing(self) -> bool:
        """Whether the clock advances."""
        with self._cond:
            return self._clock.playing

    def play(self) -> None:
        """Start playing (from the start if at the end)."""
        with self._cond:
            self._clock.play()
            self._cond.notify_all()

    def pause(self) -> None:
        """Pause and draw the frame at the current time once more."""
        with self._cond:
            self._clock.pause()
            self._redraw = True
            self._cond.notify_all()

    def toggle(self) -> bool:
        """Play if paused, pause if playing; return whether it now plays."""
        with self._cond:
            if self._clock.playing:
                self._clock.pause()
                self._redraw = True
            else:
                self._clock.play()
            self._cond.notify_all()
            return self._clock.playing

    def seek(self, time_s: float) -> None:
        """Jump to ``time_s`` [s] and draw that frame."""
        with self._cond:
            self._clock.seek(time_s)
            self._redraw = True
            self._cond.notify_all()

    def set_speed(self, speed: float) -> None:
        """Simulated seconds per wall second."""
        with self._cond:
            self._clock.speed = float(speed)

    def set_loop(self, loop: bool) -> None:
        """Wrap around at the end instead of stopping."""
        with self._cond:
            self._clock.loop = bool(loop)

    def set_duration(self, duration_s: float) -> None:
        """New results: change the length and draw the current frame again."""
        with self._cond:
            self._clock.set_duration(duration_s)
            self._redraw = True
            self._cond.notify_all()

    def stop(self, timeout: float = 2.0) -> None:
        """End the frame thread."""
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def _run(self) -> None:
        last = time.monotonic()
        while True:
            with self._cond:
                while not (self._clock.playing or self._redraw or self._stopping):
                    self._cond.wait()
                    # Paused time must not count as played time on resume.
                    last = time.monotonic()
                if self._stopping:
                    return
                now = time.monotonic()
                time_s = self._clock.advance(now - last)
                last = now
                playing = self._clock.playing
                self._redraw = False
            started = time.monotonic()
            try:
                self._render(time_s, playing)
            except Exception:  # a failed frame must not end the playback thread
                logger.exception("playback frame at t = %.3f s failed", time_s)
            if playing:
                with self._cond:
                    # Wait on the condition so stop() and pause() wake us at once.
                    remaining = self._frame_s - (time.monotonic() - started)
                    if remaining > 0 and not self._stopping:
                        self._cond.wait(remaining)
