"""A tab's settings survive a dropped connection: kept in the browser, handed back.

viser starts a new session for every websocket, so a laptop that slept, a proxy timeout
or a replica restart would otherwise greet the user with the paper's defaults. After
every update the session stores its parameters, shown cases and the optimum toggle in
the tab's ``sessionStorage`` (:func:`save_script`); a new session asks the page for them
(:func:`restore_script`), which types them into the session's "Restore state" text box,
so they reach the server as an ordinary widget update and are validated like an import.
Nothing leaves the browser tab but to its own server.
"""

from __future__ import annotations

import json
from typing import Any

STORAGE_KEY = "recs-state"
RESTORE_LABEL = "Restore state"


def state_json(params_data: dict[str, Any], visible: tuple[str, ...], optimum: bool) -> str:
    """The state a tab keeps: the parameters (JSON of the model), cases, optimum toggle."""
    return json.dumps({"params": params_data, "visible": list(visible), "optimum": optimum},
                      separators=(",", ":"))


def save_script(state: str) -> str:
    """JavaScript that keeps ``state`` in the tab's ``sessionStorage``."""
    return f"sessionStorage.setItem({json.dumps(STORAGE_KEY)}, {json.dumps(state)});"


def restore_script() -> str:
    """JavaScript that types a kept state into the "Restore state" box (once it exists)."""
    return (
        "(function(){var s=sessionStorage.getItem(" + json.dumps(STORAGE_KEY) + ");"
        "if(!s)return;var n=0;(function put(){"
        "var lab=[...document.querySelectorAll('label')].find(function(l){"
        "return l.textContent.trim()===" + json.dumps(RESTORE_LABEL) + ";});"
        # the label's own row is its nearest ancestor holding an input
        "var el=lab;while(el&&!el.querySelector('input'))el=el.parentElement;"
        "el=el&&el.querySelector('input');"
        "if(!el){if(n++<150)setTimeout(put,100);return;}"
        "var set=Object.getOwnPropertyDescriptor(HTMLInputElement.prototype,'value').set;"
        "set.call(el,s);el.dispatchEvent(new Event('input',{bubbles:true}));})();})();")


def parse_state(text: str) -> tuple[dict[str, Any], tuple[str, ...], bool]:
    """(parameters, visible cases, optimum) from a kept state.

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
    return data["params"], tuple(str(v) for v in data["visible"]), bool(data.get("optimum"))
