"""Scripts that correct how viser's page treats keys meant for the controls.

viser 1.1 moves the 3D camera with the arrow keys (and W A S D Q E) from a ``keydown``
listener on ``document``. It ignores keys typed into text fields, but not keys sent to
the other controls: an arrow key that steps a slider by one notch also turns the camera
and, because the camera moves smoothly, renders the 3D view for a dozen frames. In a
software-rendered browser that is 60–100 ms a frame: it doubled the latency of every
slider step, and the view turned under the user's hands.

:func:`key_guard_script` stops those keys on their way up, after the control handled
them (React listens on the page's root element, below ``document.body``) and before
they reach viser's listener on ``document``. Keys pressed with nothing focused, or with
the 3D canvas focused, still move the camera as viser intends.
"""

from __future__ import annotations

CAMERA_KEYS = ("ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight",
               "KeyW", "KeyA", "KeyS", "KeyD", "KeyQ", "KeyE")
"""Key codes viser's camera controls react to."""


def key_guard_script() -> str:
    """JavaScript (idempotent) that keeps camera keys sent to a control from the camera."""
    codes = ",".join(f"'{code}':1" for code in CAMERA_KEYS)
    return (
        "(function(){if(window.__recsKeyGuard)return;window.__recsKeyGuard=true;"
        f"var keys={{{codes}}};"
        "function guard(e){var t=e.target;if(!keys[e.code]||!t||t===document.body||"
        "t===document.documentElement||(t.closest&&t.closest('canvas')))return;"
        "e.stopPropagation();}"
        "document.body.addEventListener('keydown',guard);"
        "document.body.addEventListener('keyup',guard);})();")
