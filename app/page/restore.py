"""A tab's settings survive a dropped connection: kept in the browser, handed back.

viser starts a new session for every websocket, so a laptop that slept, a proxy timeout
or a replica restart would otherwise greet the user with the paper's defaults. After
every update the session puts its parameters, shown cases, the optimum toggle and the
pinned reference's parameters in a hidden element of the page (:func:`keep_html`), and a
watcher installed once per session (:func:`keeper_script`) copies them, and the name of
the results panel's open tab, to the tab's ``sessionStorage``; a new session asks the
page for them (:func:`restore_script`), which types them into the session's "Restore
state" text box, so they reach the server as an ordinary widget update and are validated
like an import, and opens the tab that was open. Nothing leaves the browser tab but to
its own server.

Why an element and not a script per update: viser's page applies a batch of widget
updates at once, but a batch with a script in it waits for a 3D frame and then keeps the
3D view rendering for a quarter of a second. In a software-rendered browser that is
60–100 ms a frame, and it was most of an update's latency.
"""

from __future__ import annotations

import html
import json
from typing import Any, NamedTuple

STORAGE_KEY = "recs-state"
TAB_KEY = "recs-tab"
RESTORE_LABEL = "Restore state"


class KeptState(NamedTuple):
    """What a tab keeps of its session."""

    params: dict[str, Any]
    """The parameters (JSON of the model)."""
    visible: tuple[str, ...]
    """The cases shown."""
    optimum: bool
    """The numerical optima asked for."""
    pinned: dict[str, Any] | None = None
    """The pinned reference's parameters, if one is pinned."""
    pinned_optimum: bool = False
    """The pinned reference holds the numerical optima."""


def state_json(params_data: dict[str, Any], visible: tuple[str, ...], optimum: bool,
               pinned: dict[str, Any] | None = None, pinned_optimum: bool = False) -> str:
    """The state a tab keeps (see :class:`KeptState`) as compact JSON."""
    return json.dumps({"params": params_data, "visible": list(visible), "optimum": optimum,
                       "pinned": pinned, "pinned_optimum": pinned_optimum},
                      separators=(",", ":"))


KEEP_CLASS = "recs-keep"


def keep_html(state: str) -> str:
    """A hidden element holding ``state``, which :func:`keeper_script` keeps."""
    return f"<div class='{KEEP_CLASS}' hidden data-state='{html.escape(state, quote=True)}'></div>"


def keeper_script() -> str:
    """JavaScript, run once per page, that copies the state of the :func:`keep_html`
    element to ``sessionStorage`` whenever it changes, and the name of a tab whenever
    one is clicked (a tab opened by the page itself, as a new session opens its first,
    must not overwrite the one a restore is about to open).
    """
    return (
        "(function(){if(window.__recsKeeper)return;var last=null;"
        "function keep(){var el=document.querySelector('." + KEEP_CLASS + "');"
        "var s=el&&el.getAttribute('data-state');if(s&&s!==last){last=s;"
        "sessionStorage.setItem(" + json.dumps(STORAGE_KEY) + ",s);}}"
        "document.addEventListener('click',function(e){var tab=e.target.closest&&"
        "e.target.closest('[role=tab]');if(tab)sessionStorage.setItem("
        + json.dumps(TAB_KEY) + ",tab.textContent);},true);"
        "window.__recsKeeper=new MutationObserver(keep);"
        "window.__recsKeeper.observe(document.body,{childList:true,subtree:true,"
        "attributes:true,attributeFilter:['data-state']});keep();})();")


def restore_script() -> str:
    """JavaScript that types a kept state into the "Restore state" box (once it exists)
    and opens the tab that was open (once it exists)."""
    return (
        "(function(){var s=sessionStorage.getItem(" + json.dumps(STORAGE_KEY) + ");"
        "if(!s)return;var t=sessionStorage.getItem(" + json.dumps(TAB_KEY) + "),m=0,"
        "user=false;document.addEventListener('pointerdown',function(e){"
        "if(e.target.closest&&e.target.closest('[role=tab]'))user=true;},true);"
        # the panel's tabs arrive one by one and the first is selected as each arrives:
        # open the kept one until it stays open for a while (or the user picks a tab)
        "if(t)(function open(){if(user)return;var tab=[...document.querySelectorAll("
        "'[role=tab]')].find(function(e){return e.textContent===t;});"
        "if(tab&&tab.getAttribute('aria-selected')!=='true')tab.click();"
        "if(m++<60)setTimeout(open,tab?250:100);})();"
        "var n=0;(function put(){"
        "var lab=[...document.querySelectorAll('label')].find(function(l){"
        "return l.textContent.trim()===" + json.dumps(RESTORE_LABEL) + ";});"
        # the label's own row is its nearest ancestor holding an input
        "var el=lab;while(el&&!el.querySelector('input'))el=el.parentElement;"
        "el=el&&el.querySelector('input');"
        "if(!el){if(n++<150)setTimeout(put,100);return;}"
        "var set=Object.getOwnPropertyDescriptor(HTMLInputElement.prototype,'value').set;"
        "set.call(el,s);el.dispatchEvent(new Event('input',{bubbles:true}));})();})();")


def parse_state(text: str) -> KeptState:
    """The :class:`KeptState` of a kept state's text.

    Raises
    ------
    ValueError
        If ``text`` is not a state this module wrote.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"restore: not a saved state ({err})") from None
    if not (isinstance(data, dict) and isinstance(data.get("params"), dict)
            and isinstance(data.get("visible"), list)):
        raise ValueError("restore: not a saved state (keys params, visible, optimum)")
    pinned = data.get("pinned")
    if pinned is not None and not isinstance(pinned, dict):
        raise ValueError("restore: not a saved state (pinned is not parameters)")
    return KeptState(data["params"], tuple(str(v) for v in data["visible"]),
                     bool(data.get("optimum")), pinned, bool(data.get("pinned_optimum")))
