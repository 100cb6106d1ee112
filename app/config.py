"""Hosting limits of the dashboard, read from environment variables.

The public demo (Docker) runs on a small machine, so a few limits are configurable
without touching code:

``RECS_MAX_SESSIONS`` (default 50)
    Browser sessions that get a dashboard. A client beyond it sees a "demo is full"
    message and no recompute state is created for it.
``RECS_MIN_RECOMPUTE_INTERVAL_S`` (default 0.0)
    Smallest time between the starts of two recomputes of one session [s]. The latest
    widget values still win and the last change is never dropped.
``RECS_MAX_UPLOAD_BYTES`` (default 65536)
    Largest parameters JSON accepted by the import button [bytes].

A value that is not a number in range stops the server at start-up with a message that
names the variable (:class:`ConfigError`), rather than being ignored.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass

DEFAULT_MAX_SESSIONS = 50
DEFAULT_MIN_RECOMPUTE_INTERVAL_S = 0.0
DEFAULT_MAX_UPLOAD_BYTES = 65536

# Upper bounds guard against typos (an extra zero or two) as much as against abuse.
_MAX_SESSIONS_LIMIT = 10_000
_MAX_INTERVAL_LIMIT_S = 60.0
_MAX_UPLOAD_LIMIT = 16 * 1024 * 1024


class ConfigError(ValueError):
    """An environment variable of the dashboard has a value it cannot use."""


@dataclass(frozen=True)
class Config:
    """The hosting limits in force.

    Attributes
    ----------
    max_sessions : int
        Sessions served with a dashboard at once.
    min_recompute_interval_s : float
        Smallest spacing of the recomputes of one session [s]; 0 means none.
    max_upload_bytes : int
        Size limit of an imported parameters file [bytes].
    """

    max_sessions: int = DEFAULT_MAX_SESSIONS
    min_recompute_interval_s: float = DEFAULT_MIN_RECOMPUTE_INTERVAL_S
    max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES


def _int_var(env: Mapping[str, str], name: str, default: int, upper: int) -> int:
    text = env.get(name)
    if text is None or text.strip() == "":
        return default
    try:
        value = int(text.strip())
    except ValueError:
        raise ConfigError(f"{name} must be a whole number from 1 to {upper}, "
                          f"got {text!r}") from None
    if not 1 <= value <= upper:
        raise ConfigError(f"{name} must be a whole number from 1 to {upper}, got {value}")
    return value


def _float_var(env: Mapping[str, str], name: str, default: float, upper: float) -> float:
    text = env.get(name)
    if text is None or text.strip() == "":
        return default
    try:
        value = float(text.strip())
    except ValueError:
        raise ConfigError(f"{name} must be a number of seconds from 0 to {upper:g}, "
                          f"got {text!r}") from None
    if not math.isfinite(value) or not 0.0 <= value <= upper:
        raise ConfigError(f"{name} must be a number of seconds from 0 to {upper:g}, "
                          f"got {text.strip()}")
    return value


def load_config(env: Mapping[str, str] | None = None) -> Config:
    """Read the limits from ``env`` (default: ``os.environ``).

    Unset or empty variables take their defaults.

    Raises
    ------
    ConfigError
        Naming the variable and the accepted range, for a value that is not usable.

    Examples
    --------
    >>> load_config({"RECS_MAX_SESSIONS": "3"}).max_sessions
    3
    """
    env = os.environ if env is None else env
    return Config(
        max_sessions=_int_var(env, "RECS_MAX_SESSIONS", DEFAULT_MAX_SESSIONS,
                              _MAX_SESSIONS_LIMIT),
        min_recompute_interval_s=_float_var(env, "RECS_MIN_RECOMPUTE_INTERVAL_S",
                                            DEFAULT_MIN_RECOMPUTE_INTERVAL_S,
                                            _MAX_INTERVAL_LIMIT_S),
        max_upload_bytes=_int_var(env, "RECS_MAX_UPLOAD_BYTES", DEFAULT_MAX_UPLOAD_BYTES,
                                  _MAX_UPLOAD_LIMIT),
    )
