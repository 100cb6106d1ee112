"""Messages in the user's words: the on-screen label first, the parameter's path after.

The model names parameters by their dotted paths (``scenario.distance_m: …``), which is
what the CLI and the JSON config speak. On screen the user sees "X [m]", so a message
shown in the dashboard reads "X [m] (scenario.distance_m): …".
"""

from __future__ import annotations

import functools
import re

from recs_model import Parameters

_GROUPS = "|".join(Parameters.model_fields)
PATH_PATTERN = re.compile(rf"\b(?:{_GROUPS})(?:\.[a-z][a-z0-9_]*)+\b")


@functools.cache
def label_of(path: str) -> str | None:
    """The dashboard's label of the parameter at dotted ``path`` (None if unknown)."""
    from .panels.controls import field_spec

    parts = tuple(path.split("."))
    axle = f"{parts[1]} " if parts[0] == "motors" and len(parts) == 3 else ""
    try:
        return axle + field_spec(parts).label
    except (KeyError, AttributeError, ValueError, TypeError):
        pass
    model = Parameters
    try:
        for name in parts[:-1]:
            model = model.model_fields[name].annotation
        info = model.model_fields[parts[-1]]
    except (KeyError, AttributeError):
        return None
    return axle + (info.title or parts[-1])


def in_user_words(message: str) -> str:
    """``message`` with every parameter path shown as ``label (path)``.

    Examples
    --------
    >>> in_user_words("scenario.distance_m: too short")
    'X [m] (scenario.distance_m): too short'
    """
    def replace(match: re.Match) -> str:
        path = match.group(0)
        label = label_of(path)
        return f"{label} ({path})" if label else path

    return PATH_PATTERN.sub(replace, message)


def number_text(value: float) -> str:
    """A field's value as its box shows it: plain digits, no exponent below 10^15
    (``15000``, ``42.5``, ``0.333``)."""
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return f"{value:.10g}" if "e" not in f"{value:.10g}" else repr(value)


def range_text(lower: float, upper: float, lower_open: bool, upper_open: bool,
               unit: str) -> str:
    """``"[5, 120] km/h"``; a bound the value may not take in round brackets."""
    left, right = ("(" if lower_open else "["), (")" if upper_open else "]")
    unit = "" if unit in ("", "–", "-") else f" {unit}"
    return f"{left}{number_text(lower)}, {number_text(upper)}{right}{unit}"


def refused_value(title: str, symbol: str, typed: str, kept: float, allowed: str,
                  unit: str, not_a_number: bool) -> str:
    """Why a typed value was refused, for beside its field (the value kept said)."""
    unit = "" if unit in ("", "–", "-") else f" {unit}"
    reason = "is not a number" if not_a_number else "is out of range"
    return (f"“{typed.strip()[:24]}” {reason}: {title} ({symbol}) takes a number in "
            f"{allowed}. Kept {number_text(kept)}{unit}.")
