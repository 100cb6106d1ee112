"""One browser session: its widgets, results, 3D scene and playback.

Threads
-------
viser callbacks (thread pool)
    Only read the widgets into a :class:`~app.panels.controls.ControlState` and submit it to
    the session's :class:`~app.worker.LatestWins` worker; playback buttons talk to the
    :class:`~app.scene.playback.Player`. They never compute.
worker thread (one per session)
    Validates the newest widget state into :class:`~recs_model.Parameters`, runs
    :func:`~recs_model.compare_cases`, and draws the table, the plots and the road.
    An invalid state shows its message and leaves the last valid results on screen.
player thread (one per session)
    Moves the vehicles at ~25 fps while playing, sleeps while paused.

Everything the threads share (the last valid table, the revision counter) is guarded by
``Session._lock``; the widgets, scene nodes and player are thread-safe themselves.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
import time
from dataclasses import dataclass

from pydantic import ValidationError

from recs_model import CaseTable, Parameters, catalogue, compare_cases
from recs_model.cases import distance_band_m
from recs_model.params import describe_validation_error, parameters_from_json
from recs_model.report.export import (
    export_zip_bytes,
    parameters_json_text,
    plots_html_text,
    scenario_stem,
    summary_csv_text,
)

from .config import Config
from .page.restore import (
    RESTORE_LABEL,
    keep_html,
    keeper_script,
    parse_state,
    restore_script,
    state_json,
)
from .page.scripts import hide_upload_toast_script, page_fixes_script
from .page.viser_compat import resend_value, run_script
from .panels.base import guarded
from .panels.controls import Controls, ControlState, merge
from .panels.cycle import CyclePanel
from .panels.explore import ExplorePanel
from .panels.results import SLOT_DEFAULTS, ResultViews, build_figures, status_html, table_html
from .scene.braking import CASE_NAMES, Kinematics, RoadScene, close
from .scene.framing import View
from .scene.playback import SPEEDS, InputHold, Player, focus_script
from .scene.road_layout import VIEW_FOV_RAD, checked_layout, road_in_view, shared_framing
from .wording import in_user_words
from .worker import LatestWins, NumbersFirst

logger = logging.getLogger(__name__)
timing_logger = logging.getLogger("recs.timing")  # RECS_LOG_TIMING=1 turns it on

SPEED_LABELS = {f"×{speed:g}": speed for speed in SPEEDS}
TIME_LABEL = "t [s]"
TIME_FOCUS_LABEL = "Time box in use"
CURSOR_EVERY_FRAMES = 3  # plot cursor and time slider at ~8 Hz, the vehicles at 25 fps
READOUT_EVERY_FRAMES = 6  # the lanes' readouts at ~4 Hz while playing (on every seek)
REFIT_RATIO = 1.5  # refit the camera when X shrinks by more than this factor (or the
# road outgrows the view)
STAGE_DELAY_S = 0.4  # a new session: between the controls + table and the rest
SCENE_DELAY_S = 0.06  # an update: between its table + plots and its 3D view
SCENE_MAX_LAG_S = 0.25  # the 3D view of results a newer input replaced is skipped, if the
# last one sent is younger than this (the 3D view still follows a drag at ~4 Hz)
SCENE_YIELD_S = 0.5  # with other sessions' numbers in flight, a 3D view waits this long
# for them; and a session's 3D view is rebuilt at most every SCENE_INTERVAL_BUSY_S (a
# newer input within replaces it), so that it lags by about that much under load
SCENE_INTERVAL_BUSY_S = 1.0
NUMBERS = NumbersFirst()  # every session of the process: whose numbers are in flight


_guarded = guarded("dashboard")


@functools.cache
def default_start() -> tuple[CaseTable, dict[str, Kinematics], dict]:
    """Results, kinematics and figures of ``Parameters()``: every session starts there.

    Computed once per process (at server warm-up) and shared: all three are never
    mutated after they are built.
    """
    table = compare_cases(Parameters())
    return table, kinematics_of(table), build_figures(table, CASE_NAMES, rev=1,
                                                      kinds=SLOT_DEFAULTS)


def kinematics_of(table: CaseTable) -> dict[str, Kinematics]:
    """The scene's kinematics of every feasible case of ``table``."""
    radius = table.params.vehicle.wheel_radius_m
    return {case.name: Kinematics.from_sim(case.sim, radius) for case in table.cases
            if case.feasible}


@dataclass(frozen=True)
class CameraFit:
    """The last automatic camera placement: for which X and view (pose, fov, aspect)."""

    distance_m: float
    view: View

    @property
    def aspect(self) -> float:
        return self.view.aspect

    @property
    def position(self) -> tuple[float, float, float]:
        return self.view.pose.position


def _camera_shape(camera) -> tuple[float, float]:
    """(vertical fov [rad], aspect) of a client camera, with defaults before it reports."""
    try:
        fov_rad, aspect = float(camera.fov), float(camera.aspect)
    except (AssertionError, AttributeError, ZeroDivisionError):
        return math.radians(75.0), 1.0
    if not (0.1 < fov_rad < 3.0 and 0.1 < aspect < 10.0):
        return math.radians(75.0), 1.0
    return fov_rad, aspect


@dataclass(frozen=True)
class Shown:
    """What the browser currently shows: which table, for which cases."""

    table: CaseTable
    visible: tuple[str, ...]


class Session:
    """The dashboard of one client.

    Parameters
    ----------
    client : viser.ClientHandle
        The browser session; all widgets and scene nodes are created on
        ``client.gui`` / ``client.scene``, so sessions never see each other's state.
    config : Config
        Hosting limits (recompute spacing, upload size).
    """

    def __init__(self, client, config: Config) -> None:
        self.client = client
        self._config = config
        self._lock = threading.Lock()
        self._submit_lock = threading.Lock()
        self._rejection: str | None = None  # why the last widget update was refused
        self._closed = False
        self._base = Parameters().model_dump()
        self._data: dict | None = None  # parameter dict of the last valid table
        self._table: CaseTable | None = None
        self._shown: Shown | None = None
        self._scene_table: CaseTable | None = None  # the results the 3D view shows
        self._scene_sent_at = -math.inf  # when it was last sent [s, time.monotonic]
        self._kin: tuple[CaseTable, dict[str, Kinematics]] | None = None  # of the 3D view
        self._rev = 0
        self._compute_s = 0.0  # compare_cases time of the update being processed [s]
        self._paused_s = 0.0  # its pause before the 3D view (SCENE_DELAY_S) [s]
        self._frame = 0
        self._cursor_s = 0.0  # playback time last shown by the plots' cursor
        self._camera_fit: CameraFit | None = None
        self._slider_hold = InputHold()  # the user is typing a time: leave the box alone
        self._time_box_focused = False  # ... or is about to: the page says so at the focus
        self._play_label = "Play"
        self._ready = False
        self._stale = False  # the table shows an earlier input's results
        self._redraw = False  # the next update redraws even unchanged results (pinning)
        # Threads first, so that an early click finds them; the worker ignores states
        # until the session is built, and gets a fresh snapshot then.
        self.player = Player(self._render, name=f"recs-player-{client.client_id}")
        self.worker = LatestWins(self._process,
                                 min_interval_s=config.min_recompute_interval_s,
                                 name=f"recs-worker-{client.client_id}")

        # The first results are the paper's defaults, computed once per process; the
        # controls and the table go out first (flush), then the 3D scene and the plots.
        table, kinematics, figures = default_start()
        gui = client.gui
        gui.set_panel_label("RECS Explorer")
        # a slider's arrow keys do not turn the camera; tooltips stay out of the way
        run_script(gui, page_fixes_script())
        gui.main_panel.dock_left()
        gui.main_panel.set_width(330)
        self.status = gui.add_html(status_html(*self._ok_message(table, None)))
        self._build_playback(gui)
        self.controls = Controls(gui, Parameters(), self._controls_changed,
                                 auto_t1_s=(table["B"].t1_s, table["C"].t1_s))
        self._build_files(gui)
        state = self.controls.snapshot()
        with self._lock:
            self._data = (merge(self._base, state.overrides), state.optimum)
            self._table, self._rev = table, 1
        self._kin = (table, kinematics)
        panel = gui.add_panel()
        tab = panel.add_tab("Results")
        panel.dock_right()
        panel.set_width(530)
        self.views = ResultViews(gui, tab, table, state.visible, rev=1,
                                 on_select=self._plot_selected)
        self.cycles = CyclePanel(client, panel, params_provider=lambda: self.table.params,
                                 max_upload_bytes=config.max_upload_bytes,
                                 on_enter_3d=self._hand_over_to_cycle)
        self.explore = ExplorePanel(client, panel, params_provider=lambda: self.table.params,
                                    config=config, apply_params=self.apply_changes)
        client.flush()
        # Give the browser a moment to lay out the controls and the table before the
        # heavy part arrives (plotly.js, meshes, shaders), so they show up first.
        time.sleep(STAGE_DELAY_S)
        self.scene = RoadScene(client.scene)
        self.views.add_plots(figures)
        self._publish(table, state.visible, draw_views=False)
        self.fit_camera(table.params.scenario.distance_m)
        client.camera.on_update(self._camera_changed)
        self._ready = True
        # a reconnected tab hands back its settings; from now on the tab keeps them
        run_script(gui, keeper_script() + restore_script())
        run_script(gui, focus_script(TIME_LABEL, TIME_FOCUS_LABEL))
        self._controls_changed()  # anything changed while the session was being built
        # Start paused at t = 0: a session costs nothing until someone presses Play.
        self.player.seek(0.0)

    # -- widgets ---------------------------------------------------------------------------
    def _build_playback(self, gui) -> None:
        with gui.add_folder("Playback"):
            self.play_button = gui.add_button("Play", hint="Play or pause the braking")
            self.play_button.on_click(self._play_clicked)
            self.time_slider = gui.add_slider(TIME_LABEL, min=0.0, max=10.0, step=0.01,
                                              initial_value=0.0,
                                              hint="Playback time (scrub to seek)")
            self.time_slider.on_update(self._scrubbed)
            self.speed = gui.add_dropdown("Speed", tuple(SPEED_LABELS), initial_value="×1",
                                          hint="Simulated seconds per second")
            self.speed.on_update(self._speed_changed)
            self.loop = gui.add_checkbox("Loop", False, hint="Start again at the end")
            self.loop.on_update(self._loop_changed)

    def _build_files(self, gui) -> None:
        with gui.add_folder("Files"):
            for label, handler in (("Export CSV (zip)", self._export_zip),
                                   ("Export summary CSV", self._export_summary),
                                   ("Export plots (HTML)", self._export_html),
                                   ("Export parameters (JSON)", self._export_json)):
                gui.add_button(label).on_click(handler)
            self.upload = gui.add_upload_button(
                "Import parameters (JSON)", mime_type="application/json,.json",
                hint=f"A parameters file as written by the JSON export or `recs export` "
                f"(at most {self._config.max_upload_bytes} bytes)")
            self.upload.on_upload(self._imported)
            self.pin_button = gui.add_button(
                "Pin as reference", color="gray",
                hint="Keep these results: the next settings are compared against them "
                "(Δ in the table, grey ghost traces in the plots)")
            self.pin_button.on_click(self._pin_clicked)
            gui.add_button("Reset to paper defaults", color="gray").on_click(self._reset)
            gui.add_button("Reset view", color="gray").on_click(self._reset_view)
        with gui.add_folder("Session", expand_by_default=False):
            # the page types this tab's kept settings in here after a reconnect
            self.restore_box = gui.add_text(
                RESTORE_LABEL, "", hint="Filled by the page itself when the connection "
                "was lost: the settings of this tab, restored")
            self.restore_box.on_update(self._restore)
            self.keep = gui.add_html("")  # the state the tab keeps (app.page.restore)
            self.time_focus_box = gui.add_text(
                TIME_FOCUS_LABEL, "0", hint=f"Set by the page itself: 1 while the "
                f"{TIME_LABEL} box has the focus, and the playback leaves it alone")
            self.time_focus_box.on_update(self._time_box_focus)

    # -- callbacks (viser thread pool): store, signal, return ---------------------------------
    def _controls_changed(self) -> None:
        if not self._closed:
            # One at a time from snapshot to submit: callbacks run on viser's thread pool,
            # and a snapshot taken earlier but submitted later would win with old values.
            with self._submit_lock:
                self._rejection = None  # a new input: the refusal of an earlier one is past
                self.worker.submit(self.controls.snapshot())

    def _plot_selected(self, slot: int) -> None:
        """A slot's dropdown picked another plot: draw it for what is shown now."""
        with self._lock:
            shown, rev = self._shown, self._rev
        if shown is not None and not self._closed:
            self.views.show_slot(slot, shown.table, shown.visible, rev, self.player.time_s)

    @_guarded
    def _pin_clicked(self, _event) -> None:
        """Pin the shown results as the reference (or unpin), and redraw with them."""
        with self._lock:
            shown = self._shown
        if shown is None:
            return
        self._set_pinned(shown.table if self.views.pinned is None else None)
        self._redraw = True  # the worker redraws the same results with (or without) it
        self._controls_changed()

    def _set_pinned(self, table: CaseTable | None) -> None:
        """Keep ``table`` as the reference (None: none), and say so on the pin button."""
        self.views.pinned = table
        if table is None:
            self.pin_button.label = "Pin as reference"
        else:
            sc = table.params.scenario
            self.pin_button.label = f"Unpin (V0 {sc.v0_kmh:g}, X {sc.distance_m:g})"

    def _hand_over_to_cycle(self) -> None:
        """The Drive cycle tab takes the 3D view (and gives it back when the braking
        scene is played or the controls change): pause the braking playback."""
        self.player.pause()
        self._set_play_label(False)

    @_guarded
    def _play_clicked(self, _event) -> None:
        self.cycles.leave_3d()
        playing = self.player.toggle()
        self._set_play_label(playing)

    @_guarded
    def _scrubbed(self, event) -> None:
        """A time typed or scrubbed: seek there; a playing playback plays on from it."""
        if event.client is None:  # our own update from the player thread
            return
        self.cycles.leave_3d()
        self._slider_hold.touch()
        self.player.seek(self.time_slider.value)
        # The page may still get playback times the server sent before it saw this edit
        # (up to a second late on a machine without a GPU): the typed time goes last.
        resend_value(self.client.gui, self.time_slider)

    @_guarded
    def _time_box_focus(self, event) -> None:
        """The page: the time box got (1) or lost (0) the focus."""
        if event.client is not None:
            self._time_box_focused = self.time_focus_box.value == "1"

    @_guarded
    def _speed_changed(self, _event) -> None:
        self.player.set_speed(SPEED_LABELS[self.speed.value])

    @_guarded
    def _loop_changed(self, _event) -> None:
        self.player.set_loop(self.loop.value)

    @_guarded
    def _reset(self, _event) -> None:
        defaults = Parameters()
        with self._lock:
            self._base = defaults.model_dump()
        self.controls.set_values(defaults)
        self._controls_changed()

    @_guarded
    def _reset_view(self, _event) -> None:
        if self.cycles.reset_view_3d():
            return
        table = self.table
        if table is not None:
            self.fit_camera(table.params.scenario.distance_m)

    @_guarded
    def _imported(self, event) -> None:
        upload = event.target.value
        limit = self._config.max_upload_bytes
        if len(upload.content) > limit:
            self._refuse_upload(upload.name, f"Import of {upload.name}: the file has "
                                f"{len(upload.content)} bytes, more than the limit of "
                                f"{limit}; nothing changed.")
            return
        try:
            params = parameters_from_json(upload.content, source=upload.name or "upload")
        except ValueError as err:
            self._refuse_upload(upload.name, f"Import failed, nothing changed: {err}")
            return
        with self._lock:
            self._base = params.model_dump()
        self.controls.set_values(params)
        self._show_status(f"Imported {upload.name}; computing …", "busy")
        self._controls_changed()

    def _refuse_upload(self, filename: str, message: str) -> None:
        """Say why an uploaded file was refused, without viser's success toast beside it."""
        with self.client.atomic():
            self._show_status(message, "error")
            run_script(self.client.gui, hide_upload_toast_script(filename or ""))

    @_guarded
    def _restore(self, event) -> None:
        """The page handed back this tab's settings from before a reconnect."""
        text = self.restore_box.value
        if event.client is None or not text:
            return
        try:
            kept = parse_state(text)
            params = Parameters.model_validate(kept.params)
            pinned = (None if kept.pinned is None
                      else Parameters.model_validate(kept.pinned))
        except (ValueError, ValidationError) as err:
            logger.info("session %s: kept state not restored: %s", self.client.client_id, err)
            return
        with self._lock:
            self._base = params.model_dump()
        if pinned is not None:
            self._set_pinned(compare_cases(pinned, optimum=kept.pinned_optimum))
        self.controls.set_values(params)
        self.controls.set_shown(kept.visible, kept.optimum)
        self.restore_box.value = ""
        self._show_status("Restored the settings of this tab after the connection was lost; "
                          "computing …", "busy")
        self._controls_changed()

    def apply_changes(self, changes: dict) -> None:
        """Set the parameters at the dotted paths of ``changes`` (on top of the last valid
        ones) in the controls and recompute, as an import does (the Explore tab's "Use
        best"). Raises ValueError for values the parameters do not accept."""
        table = self.table
        params = (table.params if table is not None else Parameters()).updated(changes)
        with self._lock:
            self._base = params.model_dump()
        self.controls.set_values(params)
        self._controls_changed()

    def _send(self, filename: str, content: bytes) -> None:
        self.client.send_file_download(filename, content, save_immediately=True)

    @_guarded
    def _export_zip(self, _event) -> None:
        if (table := self.table) is not None:
            self._send(f"{scenario_stem(table.params)}.zip", export_zip_bytes(table))

    @_guarded
    def _export_summary(self, _event) -> None:
        if (table := self.table) is not None:
            self._send(f"{scenario_stem(table.params)}_summary.csv",
                       summary_csv_text(table).encode("utf-8"))

    @_guarded
    def _export_html(self, _event) -> None:
        if (table := self.table) is not None:
            self._send(f"{scenario_stem(table.params)}_plots.html",
                       plots_html_text(table).encode("utf-8"))

    @_guarded
    def _export_json(self, _event) -> None:
        if (table := self.table) is not None:
            self._send(f"{scenario_stem(table.params)}_parameters.json",
                       parameters_json_text(table.params).encode("utf-8"))

    # -- worker thread ---------------------------------------------------------------------
    @property
    def table(self) -> CaseTable | None:
        """The last valid results (what the table, plots and exports show)."""
        with self._lock:
            return self._table

    def _compute(self, state: ControlState) -> tuple[CaseTable | None, str, str]:
        """Validate and simulate ``state``.

        Returns the table (None if ``state`` is invalid) and the status message and
        kind to show with it. Nothing is sent to the browser here: the status goes out
        together with the table and plots, as one update.
        """
        with self._lock:
            data = merge(self._base, state.overrides)
            key = (data, state.optimum)
            if key == self._data and self._table is not None:
                return self._table, *self._ok_message(self._table, None)
        try:
            params = Parameters.model_validate(data)
        except ValidationError as err:
            return None, (f"{describe_validation_error(err)} — the results shown are the "
                          "last valid ones."), "error"
        started = time.perf_counter()
        table = compare_cases(params, optimum=state.optimum)
        elapsed_s = time.perf_counter() - started
        self._compute_s = elapsed_s
        if not any(case.feasible for case in table.cases):
            reasons = "; ".join(f"case {c.name}: {c.reason}" for c in table.cases)
            return None, (f"No case can be computed: {reasons} — the results shown are the "
                          "last valid ones."), "error"
        with self._lock:
            self._data, self._table = key, table
        return table, *self._ok_message(table, elapsed_s)

    @staticmethod
    def _ok_message(table: CaseTable, elapsed_s: float | None) -> tuple[str, str]:
        """The status line of a valid table and its kind: ``ok``, or ``warn`` (amber)
        when a case is infeasible or exceeds a motor rating."""
        timing = f" in {elapsed_s * 1e3:.0f} ms" if elapsed_s is not None else ""
        done = [case.name for case in table.cases if case.feasible]
        sc = table.params.scenario
        text = (f"Cases {', '.join(done)} simulated{timing}: V0 = {sc.v0_kmh:g} km/h, "
                f"X = {sc.distance_m:g} m, kopt = {table.k_opt:.3f}.")
        notes = [f"Case {case.name} not computed: {case.reason}." for case in table.infeasible]
        warned = [case.name for case in table.cases if case.warnings]
        if warned:
            notes.append(f"Limits shaped case(s) {', '.join(warned)}: motor envelope or "
                         "friction brakes (see under the table).")
        return " ".join([text, *notes]), ("warn" if notes else "ok")

    def _process(self, state: ControlState) -> None:
        """Worker: bring the screen up to date with ``state`` (the newest one)."""
        if self._closed or not self._ready:
            return
        started = time.perf_counter()
        self._compute_s = 0.0
        self._paused_s = 0.0
        with NUMBERS.working():
            table, message, kind = self._compute(state)
        rejection = self._rejection  # refused while this state computed: say so still
        if rejection is not None and kind != "error":
            message, kind = rejection, "error"
        invalid = table is None
        if invalid:
            table = self.table
        shown = self._shown
        if invalid and shown is not None:
            self._mark_stale(shown, message)
            self._catch_up_scene()
        elif table is None or (shown is not None and shown.table is table
                               and shown.visible == state.visible and not self._stale
                               and not self._redraw):
            self._show_status(message, kind)
            self._catch_up_scene()
        else:
            self._publish(table, state.visible, status=(message, kind))
        # everything of this update is queued for the websocket now (the pause between
        # its numbers and its 3D view, SCENE_DELAY_S, is not work: it is not counted)
        timing_logger.debug("session %s: recompute-to-send %.1f ms (compute %.1f ms)",
                            self.client.client_id,
                            1e3 * (time.perf_counter() - started - self._paused_s),
                            1e3 * self._compute_s)

    def _publish(self, table: CaseTable, visible: tuple[str, ...], *,
                 status: tuple[str, str] | None = None, draw_views: bool = True) -> None:
        self.cycles.leave_3d()  # new braking results: the road shows them again
        with self._lock:
            if draw_views:
                self._rev += 1
            rev = self._rev
        new_table = self._shown is None or self._shown.table is not table
        # Build first, then send the widgets of this update in one atomic batch (every
        # batch costs the browser a layout and paint of its own), and the 3D scene's
        # changes in a second: viser's page applies a batch of widgets only at once, but
        # waits for a 3D frame (60–100 ms in software WebGL) before applying a batch
        # with anything of the scene in it.
        with NUMBERS.working():
            self._send_numbers(table, visible, rev, status, draw_views, new_table)
        numbers_sent = time.perf_counter()
        scene_new = self._scene_table is not table
        if scene_new and self._ready:
            # The browser draws the numbers first: a 3D frame in software WebGL blocks its
            # page for 60–100 ms, and the scene's batch would start one at once. A newer
            # input cuts the pause short (its numbers matter more than this 3D view), and
            # then this 3D view is not sent at all: the newer update brings its own (but
            # the 3D view never lags by more than SCENE_MAX_LAG_S, say while dragging).
            # With other sessions' numbers in flight, the view is rebuilt at most every
            # SCENE_INTERVAL_BUSY_S (a newer input within replaces it), and it waits for
            # their numbers to be sent (SCENE_YIELD_S at most).
            paused = time.perf_counter()
            newer = self.worker.wait_pending(SCENE_DELAY_S)
            busy = not newer and not NUMBERS.quiet
            if busy:
                rest = self._scene_sent_at + SCENE_INTERVAL_BUSY_S - time.monotonic()
                newer = rest > 0 and self.worker.wait_pending(rest)
                if not newer:
                    newer, _ = NUMBERS.wait_quiet(self.worker, SCENE_YIELD_S)
            self._paused_s = time.perf_counter() - paused
            max_lag = SCENE_INTERVAL_BUSY_S if busy else SCENE_MAX_LAG_S
            if newer and time.monotonic() - self._scene_sent_at < max_lag:
                scene_new = None
                timing_logger.debug("session %s: 3D view skipped for a newer input",
                                    self.client.client_id)
        if scene_new is not None:
            self._publish_scene(table, visible, scene_new)
            timing_logger.debug("session %s: 3D view sent %.1f ms after its numbers",
                                self.client.client_id,
                                1e3 * (time.perf_counter() - numbers_sent))
        self._shown = Shown(table=table, visible=visible)
        self._stale = False
        self._redraw = False
        if new_table:
            self.cycles.parameters_changed()  # recompute a shown drive cycle, if any
            self.explore.parameters_changed()  # restart a running sweep, if any

    def _send_numbers(self, table: CaseTable, visible: tuple[str, ...], rev: int,
                      status: tuple[str, str] | None, draw_views: bool,
                      new_table: bool) -> None:
        """The widgets of an update (table, plots, status, kept settings), in one batch."""
        prepared = (self.views.prepare(table, visible, rev, self.player.time_s)
                    if draw_views else None)
        with self.client.atomic():
            if self._ready:  # (not the first draw: that would overwrite what the tab kept)
                # kept by the tab with the table: what is shown is also kept
                pinned = self.views.pinned
                keep = keep_html(state_json(
                    table.params.model_dump(mode="json"), visible,
                    any(catalogue.case_spec(name).optimum for name in visible),
                    None if pinned is None else pinned.params.model_dump(mode="json"),
                    pinned is not None and any(c.spec.optimum for c in pinned.cases)))
                if keep != self.keep.content:
                    self.keep.content = keep
            if status is not None:
                self._show_status(*status)
            if prepared is not None:
                self.views.apply(prepared)
            if new_table:
                self.controls.show_k_opt(table.k_opt)
                self.controls.fit_distance_range(*distance_band_m(table.params))
                self.controls.note_auto_t1(table["B"].t1_s, table["C"].t1_s)  # None: keep

    def _publish_scene(self, table: CaseTable, visible: tuple[str, ...],
                       new_table: bool) -> None:
        """Bring the 3D view to ``table`` (lanes, road, labels, vehicles), showing the
        vehicles of ``visible``; only their visibility when ``table`` is there already."""
        distance_m = table.params.scenario.distance_m
        if self._kin is None or self._kin[0] is not table:  # (only the 3D view needs them)
            self._kin = (table, kinematics_of(table))
        kinematics = self._kin[1]
        with self.client.atomic():
            if new_table:
                self.scene.set_lanes(case.name for case in table.cases)
                self.scene.build_road(distance_m)
                self.scene.set_blocked({c.name: c.reason for c in table.infeasible})
                self.scene.set_results(kinematics)
                self._place_road(distance_m)
            self.scene.set_visible(name for name in visible if name in kinematics)
        self._scene_table = table
        self._scene_sent_at = time.monotonic()
        duration_s = self.scene.duration_s
        slider_max = max(0.01, round(duration_s + 0.005, 2))
        if self.time_slider.max != slider_max:
            self.time_slider.max = slider_max
        self.player.set_duration(duration_s)

    def _catch_up_scene(self) -> None:
        """Send the 3D view of the shown results if an update skipped it (a newer input
        was waiting) and no newer update is coming to send its own."""
        shown = self._shown
        if (shown is None or shown.table is self._scene_table
                or self.worker.wait_pending(0.0)):
            return
        self._publish_scene(shown.table, shown.visible, True)

    def _place_road(self, distance_m: float) -> None:
        """Lay the road's labels out for the camera as it was fitted; refit the camera
        instead when the road or its labels no longer fit that view, or X shrank by
        more than :data:`REFIT_RATIO` (the road would look lost in it)."""
        fit = self._camera_fit
        if fit is None:  # the session's first results: fit_camera comes next
            return
        lanes, reach_m = self.scene.lanes, self.scene.reach_m
        if (math.log(fit.distance_m / distance_m) <= math.log(REFIT_RATIO)
                and road_in_view(fit.view, distance_m, len(lanes), reach_m)):
            layout, problems = checked_layout(fit.view, distance_m, lanes, reach_m)
            if not problems:
                self.scene.set_layout(layout)
                return
        self.fit_camera(distance_m)

    def _mark_stale(self, shown: Shown, message: str) -> None:
        """The controls hold an input that cannot be computed: say so in the status and
        mark the table as the last valid input's, until a valid one arrives."""
        with self._lock:
            rev = self._rev
        sc = shown.table.params.scenario
        note = (f"Shown: the results of the last valid input (V0 = {sc.v0_kmh:g} km/h, "
                f"X = {sc.distance_m:g} m), not of the controls.")
        content = table_html(shown.table, shown.visible, rev, stale=note)
        with self.client.atomic():
            self._show_status(message, "error")
            self.views.table.content = content
        self._stale = True

    def reject_input(self, message: str) -> None:
        """Show why a widget update was refused; the last valid results stay (and an
        update already computing shows this message too, not its own)."""
        message = f"{message} — the results shown are the last valid ones."
        with self._submit_lock:
            self._rejection = message
        self._show_status(message, "error")

    def _show_status(self, message: str, kind: str) -> None:
        content = status_html(in_user_words(message), kind)
        if content != self.status.content:
            self.status.content = content

    # -- player thread -----------------------------------------------------------------------
    def _render(self, time_s: float, playing: bool) -> None:
        if not self._ready:
            return
        self._frame += 1
        self.scene.draw(time_s, self.client.atomic,
                        arrows=playing and self._frame % CURSOR_EVERY_FRAMES == 0,
                        readouts=not playing or self._frame % READOUT_EVERY_FRAMES == 0)
        # The cursor script makes the browser render a 3D frame too: skip it (and the
        # slider) when the time has not moved, e.g. when new results arrive paused.
        if (not playing or self._frame % CURSOR_EVERY_FRAMES == 0) and \
                time_s != self._cursor_s:
            self._cursor_s = time_s
            if not (self._time_box_focused or self._slider_hold.active):
                self.time_slider.value = round(min(time_s, self.time_slider.max), 2)
            self.views.move_cursor(time_s)
        if not playing:
            # (the player's state now, not the frame's: Play may have been pressed while
            # this paused frame was drawn)
            self._set_play_label(self.player.playing)

    def _set_play_label(self, playing: bool) -> None:
        label = "Pause" if playing else "Play"
        if label != self._play_label:
            self._play_label = label
            self.play_button.label = label

    # -- lifecycle ---------------------------------------------------------------------------
    def fit_camera(self, distance_m: float) -> None:
        """Point this client's camera at all lanes, the road up to the stop line and the
        road's labels, and lay the labels out for that view."""
        camera = self.client.camera
        _, aspect = _camera_shape(camera)
        pose, layout = shared_framing(distance_m, self.scene.lanes, VIEW_FOV_RAD, aspect,
                                      reach_m=self.scene.reach_m)
        fit = self._camera_fit
        # Neighbouring X share a framing: the camera stays where it is if it is there
        # already and nobody moved it (each of its setters costs viser ~0.3 ms of maths).
        placed = (fit is not None and fit.view.pose == pose and fit.view.fov_rad == VIEW_FOV_RAD
                  and close(camera.position, pose.position, atol=0.05)
                  and close(camera.look_at, pose.look_at, atol=0.05))
        with self.client.atomic():
            if not placed:
                camera.fov = VIEW_FOV_RAD
                camera.up_direction = pose.up
                camera.position = pose.position
                camera.look_at = pose.look_at  # after the position, which moves look_at too
            self.scene.set_layout(layout)
        self._camera_fit = CameraFit(distance_m=distance_m, view=layout.view)

    def _camera_changed(self, camera) -> None:
        """Refit when the view's shape changed under a camera nobody has moved.

        The browser reports its canvas before the side panels are docked, so the first
        fit sees a wider view than the one that ends up on screen; a resized window
        changes it too.
        """
        fit = self._camera_fit
        if fit is None or self._closed:
            return
        _, aspect = _camera_shape(camera)
        untouched = close(camera.position, fit.position, atol=0.05)
        if untouched and abs(aspect / fit.aspect - 1.0) > 0.05:
            self.fit_camera(fit.distance_m)

    def close(self) -> None:
        """Stop the session's threads (client gone or server stopping)."""
        self._closed = True
        self.worker.stop()
        self.player.stop()
        self.cycles.close()
        self.explore.close()
