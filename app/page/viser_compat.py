"""Every use of a viser private name, in one place.

The dashboard otherwise uses only viser's public API. Four things need more, and each
is fenced here, with :data:`PRIVATE_NAMES` listing what it touches so that
:func:`missing_private_names` (run by the test suite) fails CI, not users, when a viser
upgrade moves one:

1. **Running a script in the page** (:func:`run_script`): viser 1.1 has no public call;
   the plots' playback cursor is moved by a tiny script sent in the message viser
   itself uses to ship plotly.js (``RunJavascriptMessage``).
2. **Sending a widget's value again** (:func:`resend_value`): viser's setter skips a
   value equal to the one it holds, but a time typed while the braking plays must be
   the last value the page gets, after the playback's writes that were already on the
   way (``GuiUpdateMessage`` through the GUI's websocket interface).
3. **Widget updates viser cannot cast** and 4. **frames that are not msgpack**
   (:func:`install`). Two places in viser 1.1 raise on what a hostile or broken client
   sends, before any callback of ours runs:

- a ``GuiUpdateMessage`` whose value cannot be cast to the widget's type (a string or
  a list for a slider) raises inside viser's handler task: the user sees nothing and
  the server log gets "Task exception was never retrieved";
- a frame that is not msgpack raises in the connection's consumer: that connection
  dies with "connection handler failed" and a traceback in the log.

:func:`install` wraps both: the first is turned into a callback (so the session can show
"V0 [km/h]: expected a number, got 'fast'" and keep its results), the second closes just
that connection with status 1003 and one warning line. The wrappers call viser's own
code for every well-formed message, so nothing else changes. :func:`install` must run
before the ``ViserServer`` is built. Pinned to viser 1.1.x (pyproject).

4. **The type hints of a handle's properties** (:func:`install`): viser 1.1 works them
   out with ``typing.get_type_hints`` once per handle (30–190 µs) in a
   ``functools.cached_property``, which in Python 3.11 takes one lock shared by every
   handle of every session: fifty sessions creating scene nodes queued on it (8 % of the
   server's time in the 50-session soak). :func:`install` caches them per properties
   class instead, without a lock (the hints of a class never change).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

logger = logging.getLogger("recs.wire")

RejectCallback = Callable[[int, str, dict[str, Any], Exception], None]

_on_reject: RejectCallback | None = None
_installed = False

PRIVATE_NAMES = (
    ("viser._messages", "RunJavascriptMessage"),
    ("viser._messages", "GuiUpdateMessage"),
    ("viser._assignable_props_api", "AssignablePropsBase._impl"),
    ("viser._gui_handles", "_GuiHandleState.uuid"),
    ("viser._gui_handles", "_GuiHandleState.value"),
    ("viser._gui_api", "GuiApi._handle_gui_updates"),
    ("viser._gui_api", "GuiApi._gui_input_handle_from_uuid"),
    ("viser._gui_api", "GuiApi._websock_interface"),
    ("viser.infra._infra", "_message_consumer"),
    ("viser._assignable_props_api", "AssignablePropsBase._prop_hints"),
)
"""(module, attribute path) of every private viser name used here."""


def missing_private_names() -> list[str]:
    """The entries of :data:`PRIVATE_NAMES` the installed viser lacks (empty: all there).

    Instance attributes set in ``__init__`` are looked up in the class's source, and
    the fields of a dataclass in its fields, as neither exists on the class itself.
    """
    import dataclasses
    import importlib
    import inspect
    import re

    missing = []
    for module_name, path in PRIVATE_NAMES:
        try:
            obj = importlib.import_module(module_name)
        except ImportError:
            missing.append(f"{module_name} (module)")
            continue
        for part in path.split("."):
            if hasattr(obj, part):
                obj = getattr(obj, part)
            elif inspect.isclass(obj) and dataclasses.is_dataclass(obj) and part in {
                    f.name for f in dataclasses.fields(obj)}:
                break  # a field of a dataclass
            elif inspect.isclass(obj) and re.search(rf"self\.{part}\s*[:=]",
                                                    inspect.getsource(obj)):
                break  # an instance attribute that the class's __init__ sets
            else:
                missing.append(f"{module_name}.{path}")
                break
    return missing


def run_script(gui, source: str) -> bool:
    """Run JavaScript ``source`` in the page of ``gui``'s client; False if viser cannot.

    Uses viser's ``RunJavascriptMessage`` through the GUI's websocket interface.
    """
    try:
        from viser._messages import RunJavascriptMessage

        gui._websock_interface.queue_message(RunJavascriptMessage(source=source))
    except (ImportError, AttributeError):  # pragma: no cover - other viser versions
        return False
    except RuntimeError as err:
        # viser 1.1 pulses an asyncio.Event from the calling thread after the message is
        # in its buffer; under load that races the event loop ("deque mutated during
        # iteration", seen in the 50-session soak). The message is queued all the same.
        logger.debug("run_script: viser's wake-up raced the event loop: %s", err)
    return True


def resend_value(gui, handle) -> bool:
    """Send ``handle``'s value to ``gui``'s client again, unchanged; False if viser cannot.

    The page applies its messages in order, so this value replaces any the server sent
    before it, however late the page gets to them.
    """
    try:
        from viser._messages import GuiUpdateMessage

        state = handle._impl
        gui._websock_interface.queue_message(GuiUpdateMessage(state.uuid,
                                                              {"value": state.value}))
    except (ImportError, AttributeError):  # pragma: no cover - other viser versions
        return False
    except RuntimeError as err:  # the same wake-up race as in run_script
        logger.debug("resend_value: viser's wake-up raced the event loop: %s", err)
    return True


def _label_of(gui_api, uuid: str) -> str:
    handle = gui_api._gui_input_handle_from_uuid.get(uuid)
    return getattr(handle, "label", None) or uuid


def install(on_reject: RejectCallback) -> None:
    """Wrap viser's update handler and frame consumer (idempotent).

    Parameters
    ----------
    on_reject : callable
        ``on_reject(client_id, widget_label, updates, error)``, called from the event
        loop for every rejected widget update; it must not block.
    """
    global _on_reject, _installed
    _on_reject = on_reject
    if _installed:
        return
    import msgspec
    from viser import _gui_api
    from viser.infra import _infra

    original_update = _gui_api.GuiApi._handle_gui_updates

    async def guarded_update(self, client_id, message):
        try:
            await original_update(self, client_id, message)
        except (TypeError, ValueError, OverflowError, AssertionError) as err:
            label = _label_of(self, message.uuid)
            logger.info("client %s: rejected update of %r: %s", client_id, label, err)
            if _on_reject is not None:
                _on_reject(client_id, label, dict(message.updates), err)

    _gui_api.GuiApi._handle_gui_updates = guarded_update

    original_consumer = _infra._message_consumer

    async def guarded_consumer(websocket, handle_message, message_class):
        try:
            await original_consumer(websocket, handle_message, message_class)
        except (msgspec.DecodeError, msgspec.ValidationError, KeyError, TypeError,
                AttributeError, ValueError) as err:
            logger.warning("closing a connection that sent a malformed frame: %s", err)
            await websocket.close(1003, "malformed message")

    _infra._message_consumer = guarded_consumer
    _cache_prop_hints()
    _installed = True


_PROP_HINTS: dict[type, dict[str, Any]] = {}


def _cache_prop_hints() -> None:
    """Share the type hints of each properties class among its handles (see item 4)."""
    from typing import get_type_hints

    from viser import _assignable_props_api

    def prop_hints(self) -> dict[str, Any]:
        cls = type(self._impl.props)
        hints = _PROP_HINTS.get(cls)
        if hints is None:  # (two threads may both compute it: the same dict either way)
            hints = _PROP_HINTS[cls] = get_type_hints(cls)
        return hints

    _assignable_props_api.AssignablePropsBase._prop_hints = property(prop_hints)


def describe_rejection(label: str, updates: dict[str, Any], error: Exception) -> str:
    """The one line shown to the user for a rejected update."""
    if "value" in updates:
        got = repr(updates["value"])
        if len(got) > 40:
            got = got[:37] + "..."
        return f"{label}: expected a number, got {got}; ignored"
    return f"{label}: rejected a malformed update ({type(error).__name__}); ignored"
