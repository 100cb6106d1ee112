"""The fenced uses of viser's private names (app.page.viser_compat), against the installed viser.

A viser upgrade that moves one of them must fail here, in CI, not in front of users: the
names are checked to exist, and each patch is exercised on a real in-process viser
server with a headless websocket client (an update viser cannot cast, a garbage frame,
a script run in the page).
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import threading

import pytest
import viser
from conftest import free_port

from app.page import viser_compat
from app.viser_client import ViserClient


def test_every_private_name_exists_in_the_installed_viser():
    assert viser_compat.missing_private_names() == []


@pytest.mark.slow
def test_the_name_check_can_fail(monkeypatch):
    monkeypatch.setattr(viser_compat, "PRIVATE_NAMES", (
        *viser_compat.PRIVATE_NAMES, ("viser._gui_api", "GuiApi._no_such_thing"),
        ("viser._no_such_module", "x")))
    assert viser_compat.missing_private_names() == [
        "viser._gui_api.GuiApi._no_such_thing", "viser._no_such_module (module)"]


@pytest.fixture(scope="module")
def server():
    """A viser server with the guards installed first; each client gets a slider."""
    rejected: list[tuple[int, str, dict]] = []
    viser_compat.install(lambda cid, label, updates, err: rejected.append(
        (cid, label, updates)))
    with contextlib.redirect_stdout(io.StringIO()):
        srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    connected = threading.Event()
    scripted = {}

    def on_connect(client):
        slider = client.gui.add_slider("V0 [km/h]", min=5.0, max=120.0, step=1.0,
                                       initial_value=30.0)
        scripted[f"resent {client.client_id}"] = viser_compat.resend_value(client.gui, slider)
        scripted[client.client_id] = viser_compat.run_script(
            client.gui, "window.__recs_probe = 42;")
        connected.set()

    srv.on_client_connect(on_connect)
    yield srv, rejected, scripted, connected
    with contextlib.redirect_stdout(io.StringIO()):
        srv.stop()


def _run(coro):
    """Run ``coro`` to completion on a fresh event loop in its own thread (Playwright's
    sync API keeps a loop running in the main thread once the browser tests have run)."""
    out: dict = {}

    def target():
        try:
            out["value"] = asyncio.run(asyncio.wait_for(coro, 30))
        except BaseException as err:  # re-raised in the test's thread
            out["error"] = err

    thread = threading.Thread(target=target)
    thread.start()
    thread.join(60)
    if "error" in out:
        raise out["error"]
    return out["value"]


def test_an_update_viser_cannot_cast_reaches_the_callback(server):
    srv, rejected, scripted, _ = server
    url = f"ws://127.0.0.1:{srv.get_port()}"

    async def scenario():
        async with ViserClient(url) as client:
            assert await client.wait_for(lambda: any(
                c.label == "V0 [km/h]" for c in client.components.values()))
            slider = client.find("V0 [km/h]")
            await client.set_value(slider, "fast")
            for _ in range(100):
                if rejected:
                    break
                await asyncio.sleep(0.05)
            # the connection survived and still works
            await client.set_value(slider, 40.0)
            await asyncio.sleep(0.2)
            return client.closed_reason, client.messages

    closed, messages = _run(scenario())
    assert closed is None
    assert rejected and rejected[0][1] == "V0 [km/h]" and rejected[0][2] == {"value": "fast"}
    # the script reached the page in the message viser uses for plotly.js
    assert any(m.get("type") == "RunJavascriptMessage"
               and m.get("source") == "window.__recs_probe = 42;" for m in messages)
    # and the slider's value went out again though it had not changed
    uuid = next(m["uuid"] for m in messages if m.get("type") == "GuiSliderMessage")
    assert any(m.get("type") == "GuiUpdateMessage" and m.get("uuid") == uuid
               and m["updates"] == {"value": 30.0} for m in messages)
    assert all(scripted.values())


def test_a_garbage_frame_closes_only_that_connection(server):
    srv, *_ = server
    url = f"ws://127.0.0.1:{srv.get_port()}"

    async def scenario():
        async with ViserClient(url) as bystander, ViserClient(url) as rogue:
            await rogue.send_raw(b"\xc1\x00garbage" * 10)
            await rogue.wait_for(lambda: False, timeout=3.0)
            await bystander.send({"type": "ViewerCameraMessage", "wxyz": [1.0, 0, 0, 0],
                                  "position": [0.0, -9.0, 5.0], "fov": 1.0, "near": 0.01,
                                  "far": 1000.0, "image_height": 800, "image_width": 1280,
                                  "look_at": [0.0, 0.0, 0.0], "up_direction": [0, 0, 1.0]})
            await asyncio.sleep(0.3)
            return rogue.closed_reason, bystander.closed_reason

    rogue_closed, bystander_closed = _run(scenario())
    assert rogue_closed is not None and "1003" in rogue_closed
    assert bystander_closed is None


@pytest.mark.slow
def test_handles_share_their_property_hints_and_still_cast_and_send(server):
    from typing import get_type_hints

    srv, *_ = server
    first = srv.scene.add_label("/probe/a", "a", position=(0.0, 0.0, 0.0))
    second = srv.scene.add_label("/probe/b", "b", position=(1.0, 0.0, 0.0))
    box = srv.scene.add_box("/probe/box", color=(10, 20, 30), dimensions=(1.0, 2.0, 3.0))
    try:
        # one dict per properties class, equal to what viser itself would work out
        assert first._prop_hints is second._prop_hints
        assert first._prop_hints == get_type_hints(type(first._impl.props))
        assert box._prop_hints == get_type_hints(type(box._impl.props))
        # assignment still goes through viser's checks and reaches the properties
        second.text = "b2"
        box.dimensions = (2.0, 2.0, 2.5)
        assert second.text == "b2" and tuple(box.dimensions) == (2.0, 2.0, 2.5)
        assert second._impl.props.text == "b2"
    finally:
        for handle in (first, second, box):
            handle.remove()
