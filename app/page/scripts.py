"""Scripts that correct three things viser's page does on its own.

Keys meant for the controls
---------------------------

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

Tooltips over the controls
--------------------------
viser shows a control's help (``hint``) as a tooltip above it after half a second of
hover, and keeps it up while the pointer stays, also while the user types into the
control's number box: the help then covers the controls above the one in use, for as
long as it is used. :data:`TOOLTIP_CSS` hides tooltips while a text field has the focus.
(Mantine's tooltips already let clicks through and close when a control is pressed.)

A success toast for a refused file
----------------------------------
viser's upload button announces "File uploaded successfully." as soon as the bytes have
arrived, before the server has read them. When the file is then refused, the page would
show a green success beside the red reason. :func:`hide_upload_toast_script` hides that
toast of the refused file (the status line says what happened).
"""

from __future__ import annotations

import json

CAMERA_KEYS = ("ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight",
               "KeyW", "KeyA", "KeyS", "KeyD", "KeyQ", "KeyE")
"""Key codes viser's camera controls react to."""


TOOLTIP_CSS = ("body:has(input:focus) .mantine-Tooltip-tooltip,"
               "body:has(textarea:focus) .mantine-Tooltip-tooltip{visibility:hidden}")
"""Tooltips are hidden while a control is typed into."""


def page_fixes_script() -> str:
    """JavaScript (idempotent) that installs every fix of this module but the toast's."""
    return key_guard_script() + (
        "(function(){if(document.getElementById('recs-page-css'))return;"
        "var s=document.createElement('style');s.id='recs-page-css';"
        f"s.textContent={json.dumps(TOOLTIP_CSS)};document.head.appendChild(s);}})();")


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


UPLOAD_TOAST_TEXT = "File uploaded successfully."
"""What viser 1.1's upload button says once a file's bytes have arrived."""


def hide_upload_toast_script(filename: str) -> str:
    """JavaScript that hides viser's upload success toast of ``filename`` (for a file
    that was refused). It looks for the toast for up to 3 s, as it may not be up yet."""
    return (
        "(function(name){var n=0;(function hide(){var done=false;"
        "document.querySelectorAll('.mantine-Notification-root').forEach(function(el){"
        "var text=el.textContent||'';if(text.indexOf(" + json.dumps(UPLOAD_TOAST_TEXT) + ")>=0"
        "&&text.indexOf(name)>=0){el.style.display='none';el.setAttribute('data-recs-refused','');"
        "done=true;}});if(!done&&n++<30)setTimeout(hide,100);})();})"
        f"({json.dumps(filename)});")
