"""The "Explore" tab: a built-in study or a sweep over one or two parameters.

A session makes one :class:`ExplorePanel` in its right-hand panel. The tab offers the
studies of :func:`~recs_model.studies.study_names` and a sweep of one or two parameter
paths (a range and a count each), runs it for the session's current parameters on the
panel's own :class:`~app.worker.LatestWins` worker, and shows a progress bar, the
figure that ``recs sweep --out`` / ``recs study --out`` writes (with the current point
marked), a result line (the best grid point of the chosen case), "Use best" (which
loads that point's values into the session's controls) and the exports, byte-for-byte
the CLI's files.

Threads and fair share
----------------------
viser callbacks (thread pool)
    Only read the widgets into an :class:`ExploreSpec`, check it and submit it. A new
    request sets the cancel event of the one running (latest wins).
worker thread (one per panel, started by the first Run)
    Waits for a process-wide slot (:func:`app.config.sweep_slots`, at most
    ``RECS_MAX_PARALLEL_SWEEPS`` runs at once; "queued (n ahead)" meanwhile), then runs
    :func:`~recs_model.sweep.run_sweep` / :func:`~recs_model.studies.run_study` with
    ``progress`` and ``cancel``. Grids over ``RECS_MAX_SWEEP_POINTS`` are refused.
    The batches run inside :func:`recs_model.engine.runner.background`, on idle-policy
    threads of their own: a sweep takes only the CPU that the live recomputes of every
    session leave (``benchmarks/soak.py --sweepers`` measures it). The worker itself
    (planning and rows, in Python, holding the GIL) keeps its normal priority.

When the session's parameters change (:meth:`ExplorePanel.parameters_changed`), a
running sweep is cancelled and started again for the new parameters.
"""

from __future__ import annotations

import functools
import html
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from recs_model import Parameters, background, catalogue
from recs_model.report import figures as rf
from recs_model.report.export import study_export_files, sweep_export_files
from recs_model.report.study_figures import study_spec, sweep_spec
from recs_model.studies import STUDY_HELP, StudyResult, run_study, study_names
from recs_model.sweep import SweepCancelled, SweepResult, make_axis, run_sweep

from ..config import Config, sweep_slots
from ..wording import label_of
from ..worker import LatestWins
from .base import Host, StatusLine, guarded, send_download, status_html
from .results import PLOT_CONFIG, FigureJson

logger = logging.getLogger(__name__)
timing_logger = logging.getLogger("recs.timing")  # RECS_LOG_TIMING=1 turns it on

TAB_LABEL = "Explore"
STATUS_CLASS = "recs-explore-status"
RESULT_CLASS = "recs-explore-result"
PLOT_ASPECT = 0.8
SWEEP_1 = "Sweep one parameter"
SWEEP_2 = "Sweep two parameters"
COLUMN = "sim_energy_kws"
SWEEP_PATHS = ("scenario.v0_kmh", "scenario.distance_m", "scenario.k_baseline",
               "motors.front.resistance_ohm", "motors.rear.resistance_ohm", "tire.d_peak",
               "vehicle.mass_kg")
DEFAULT_RANGES = {"scenario.v0_kmh": (20.0, 60.0, 9), "scenario.distance_m": (20.0, 60.0, 9),
                  "scenario.k_baseline": (0.0, 1.0, 11),
                  "motors.front.resistance_ohm": (0.1, 3.0, 11),
                  "motors.rear.resistance_ohm": (0.5, 6.0, 11), "tire.d_peak": (0.6, 1.2, 7),
                  "vehicle.mass_kg": (1200.0, 2400.0, 7)}
CASES = tuple(s.name for s in catalogue.CASES if not s.optimum)
HINT = ("Pick a study or a sweep and press Run: it is computed for the parameters of the "
        "controls (a change of them cancels a running sweep and starts it again).")


def path_label(path: str) -> str:
    """The dropdown label of a sweep path, e.g. ``"V0 [km/h] (scenario.v0_kmh)"``."""
    return f"{label_of(path) or path} ({path})"


PATH_OF_LABEL = {path_label(p): p for p in SWEEP_PATHS}


@dataclass(frozen=True)
class ExploreSpec:
    """What to run: a study (``study`` set) or a sweep over ``axes``.

    ``axes`` holds ``(path, start, stop, n)`` per swept path; ``case`` is the case the
    result line and "Use best" are about.
    """

    study: str | None = None
    axes: tuple[tuple[str, float, float, int], ...] = ()
    case: str = "F"

    @property
    def title(self) -> str:
        if self.study is not None:
            return f"study {self.study}"
        return "sweep of " + " × ".join(f"{p}={a:g}:{b:g}:{n}" for p, a, b, n in self.axes)

    def n_points(self) -> int | None:
        """Grid points of a sweep (None for a study: the study knows)."""
        if self.study is not None:
            return None
        return math.prod(n for *_, n in self.axes)

    def sweep_arguments(self, max_points: int) -> tuple[list, dict]:
        """``(axes, options)`` for :func:`~recs_model.sweep.run_sweep`.

        Raises
        ------
        ValueError
            A bad axis (naming the path) or a grid over ``max_points``, naming
            ``RECS_MAX_SWEEP_POINTS``.
        """
        axes = [make_axis(p, a, b, n) for p, a, b, n in self.axes]
        check_budget(self.n_points(), max_points, self.title)
        return axes, {"max_points": max_points}


def check_budget(n_points: int | None, max_points: int, what: str) -> None:
    """Refuse more than ``max_points`` grid points, naming the variable and the limit."""
    if n_points is not None and n_points > max_points:
        raise ValueError(f"{what}: {n_points} points exceed RECS_MAX_SWEEP_POINTS = "
                         f"{max_points} (the limit of this server); use fewer points")


def _budget_message(err: ValueError, max_points: int) -> str:
    text = str(err)
    if "exceed the budget" in text:
        return f"{text} (RECS_MAX_SWEEP_POINTS = {max_points} on this server)"
    return text


def sweep_of(result: SweepResult | StudyResult) -> SweepResult | None:
    return result if isinstance(result, SweepResult) else result.sweep


def best_row(result: SweepResult | StudyResult, case: str) -> tuple[dict | None, str]:
    """The best grid row (largest sim energy) of ``case`` (or of the sweep's first case
    if it has no ``case``) and the case used."""
    sweep = sweep_of(result)
    if sweep is None or not sweep.axes:
        return None, case
    if case not in sweep.cases:
        case = sweep.cases[0]
    return sweep.best(case, COLUMN), case


def current_point(result: SweepResult | StudyResult) -> dict[str, float]:
    """The values of the swept paths in the parameters the result started from.

    A path left unset there (None: a value the model derives, such as trajectory 2's t1
    from 2X/V0) has no current value and is left out; the t1 study marks the derived
    t1 itself.
    """
    sweep = sweep_of(result)
    if sweep is None:
        return {}
    data = result.params.model_dump()
    out = {}
    for axis in sweep.axes:
        value = data
        for part in axis.path.split("."):
            value = value[part]
        if value is not None:
            out[axis.path] = float(value)
    return out


def _fmt_point(point: dict) -> str:
    return ", ".join(f"{label_of(p) or p} = {v:g}" for p, v in point.items())


def result_line(result: SweepResult | StudyResult, case: str) -> str:
    """``Best of case F (sim energy): 123.4 kWs at V0 [km/h] = 60; current: V0 … = 40``."""
    row, case = best_row(result, case)
    current = current_point(result)
    parts = []
    if row is not None:
        sweep = sweep_of(result)
        at = {a.path: row[a.path] for a in sweep.axes}
        parts.append(f"Best of case {case} ({COLUMN}): {row[COLUMN]:.3f} kWs at "
                     f"{_fmt_point(at)}")
    elif isinstance(result, StudyResult) and result.summary:
        parts.append(result.summary[0])
    else:
        parts.append(f"No feasible point for case {case}")
    if current:
        parts.append(f"current: {_fmt_point(current)}")
    return "; ".join(parts) + "."


def _mark_current(spec: dict, result, current: dict[str, float]) -> None:
    """Mark the current point: a dashed vertical line on a 1-D plot, a white cross on
    every heat map of a 2-D one."""
    sweep = sweep_of(result)
    if sweep is None or not current:
        return
    layout = spec.setdefault("layout", {})
    paths = [a.path for a in sweep.axes]
    if len(paths) == 1:
        x = current[paths[0]]
        layout.setdefault("shapes", []).append(
            {"type": "line", "xref": "x", "yref": "paper", "x0": x, "x1": x, "y0": 0,
             "y1": 1, "line": {"color": "#222", "width": 1.5, "dash": "dot"},
             "name": "current"})
        layout.setdefault("annotations", []).append(
            {"xref": "x", "yref": "paper", "x": x, "y": 1.0, "yanchor": "bottom",
             "text": f"current {x:g}", "showarrow": False, "font": {"size": 10}})
        return
    x, y = current[paths[0]], current[paths[1]]
    axes_used = sorted({(t.get("xaxis", "x"), t.get("yaxis", "y")) for t in spec["data"]
                        if t.get("type") == "heatmap"}) or [("x", "y")]
    for i, (xa, ya) in enumerate(axes_used):
        spec["data"].append({"type": "scatter", "x": [x], "y": [y], "mode": "markers",
                             "name": "current", "showlegend": i == 0, "xaxis": xa,
                             "yaxis": ya, "marker": {"symbol": "x", "size": 11,
                                                     "color": "white",
                                                     "line": {"color": "black", "width": 1}}})


def explore_figure(result: SweepResult | StudyResult, rev: int) -> FigureJson:
    """The CLI's figure of ``result`` (``sweep.html`` / ``study_NAME.html``) with the
    current point marked, ``layout.meta = {"recs": "explore", "rev", "current"}``."""
    spec = sweep_spec(result, COLUMN) if isinstance(result, SweepResult) else study_spec(result)
    current = current_point(result)
    _mark_current(spec, result, current)
    rf.merge(spec.setdefault("layout", {}), {
        "meta": {"recs": "explore", "rev": rev, "current": current},
        "margin": {"l": 56, "r": 12, "t": 56, "b": 44},
        "title": {"font": {"size": 13}, "x": 0.02, "xanchor": "left"}})
    spec["config"] = PLOT_CONFIG
    return FigureJson(spec)


def export_files(result: SweepResult | StudyResult) -> dict[str, str]:
    """What ``recs sweep --out`` / ``recs study NAME --out`` writes for ``result``."""
    if isinstance(result, SweepResult):
        return sweep_export_files(result)
    return study_export_files(result)


_guarded = guarded("explore panel", "the result shown is the last valid one")


class ExplorePanel:
    """The "Explore" tab of one session.

    Parameters
    ----------
    client : viser.ClientHandle
    panel : viser.PanelHandle
        The session's right-hand panel; the tab is added to it.
    params_provider : callable
        ``params_provider()``: the session's current valid Parameters (or None);
        called on the worker thread.
    config : Config
        ``max_parallel_sweeps`` and ``max_sweep_points``.
    apply_params : callable
        ``apply_params({path: value})`` loads values into the session's controls and
        recomputes ("Use best").
    """

    def __init__(self, client, panel, params_provider: Callable[[], Parameters | None],
                 config: Config, apply_params: Callable[[dict], None]) -> None:
        self.client = client
        self._gui = gui = client.gui
        self._params_provider = params_provider
        self._apply_params = apply_params
        self._max_points = int(config.max_sweep_points)
        self._slots = sweep_slots(int(config.max_parallel_sweeps))
        self._lock = threading.Lock()
        self._closed = False
        self._worker: LatestWins | None = None
        self._cancel: threading.Event | None = None
        self._running: ExploreSpec | None = None  # the spec being run now
        self._wanted: ExploreSpec | None = None  # the spec asked for last
        self._result: SweepResult | StudyResult | None = None
        self._result_case = "F"
        self._rev = 0
        self._plot = None
        self.tab = panel.add_tab(TAB_LABEL)
        kinds = (*study_names(), SWEEP_1, SWEEP_2)
        labels = tuple(PATH_OF_LABEL)
        with self.tab:
            self.kind = gui.add_dropdown(
                "Explore", kinds, initial_value=SWEEP_1,
                hint="A built-in study (" + "; ".join(f"{k}: {v}" for k, v in
                                                       STUDY_HELP.items()) + ") or a sweep")
            self.kind.on_update(self._kind_changed)
            self.axis_widgets = []
            for i, path in enumerate(("scenario.v0_kmh", "scenario.distance_m")):
                start, stop, n = DEFAULT_RANGES[path]
                widgets = {
                    "path": gui.add_dropdown(f"Parameter {i + 1}", labels,
                                             initial_value=path_label(path)),
                    "start": gui.add_number(f"From {i + 1}", initial_value=start),
                    "stop": gui.add_number(f"To {i + 1}", initial_value=stop),
                    "n": gui.add_number(f"Points {i + 1}", initial_value=n, min=1, step=1),
                }
                widgets["path"].on_update(functools.partial(self._path_changed, i))
                self.axis_widgets.append(widgets)
            self.case = gui.add_dropdown("Case", CASES, initial_value="F",
                                         hint="The case whose best point is reported "
                                         "and loaded by Use best")
            self.case.on_update(self._case_changed)
            self.run = gui.add_button("Run", hint="Run it for the parameters of the controls")
            self.run.on_click(self._run_clicked)
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.status = StatusLine(gui, STATUS_CLASS, status_html(HINT, "ok", STATUS_CLASS))
            self.result_html = gui.add_html("")
            self.use_best = gui.add_button("Use best", disabled=True,
                                           hint="Load the best grid point's values into "
                                           "the controls")
            self.use_best.on_click(self._use_best)
            self.export_csv = gui.add_button("Export sweep CSV", disabled=True,
                                             hint="As `recs sweep --out` / `recs study "
                                             "--out` write the CSV")
            self.export_csv.on_click(self._export_csv)
            self.export_html = gui.add_button("Export sweep plots (HTML)", disabled=True,
                                              hint="The plot in one offline page, as the "
                                              "CLI's --out")
            self.export_html.on_click(self._export_html)
        self._show_axes()

    @classmethod
    def build(cls, host: Host) -> ExplorePanel:
        """The tab in a session: "Use best" loads into the session's controls."""
        return cls(host.client, host.tabs, params_provider=host.params, config=host.config,
                   apply_params=host.apply)

    # -- state -------------------------------------------------------------------------
    @property
    def result(self) -> SweepResult | StudyResult | None:
        with self._lock:
            return self._result

    @property
    def worker(self) -> LatestWins | None:
        with self._lock:
            return self._worker

    def spec_from_widgets(self) -> ExploreSpec:
        """The widgets as an :class:`ExploreSpec` (not yet checked)."""
        kind = self.kind.value
        case = self.case.value
        if kind not in (SWEEP_1, SWEEP_2):
            return ExploreSpec(study=kind, case=case)
        count = 1 if kind == SWEEP_1 else 2
        axes = []
        for widgets in self.axis_widgets[:count]:
            n = float(widgets["n"].value)
            if not n.is_integer():
                raise ValueError(f"Points of {PATH_OF_LABEL[widgets['path'].value]}: a whole "
                                 f"number, not {n:g}")
            axes.append((PATH_OF_LABEL[widgets["path"].value], float(widgets["start"].value),
                         float(widgets["stop"].value), int(n)))
        return ExploreSpec(axes=tuple(axes), case=case)

    def request(self, spec: ExploreSpec) -> None:
        """Run ``spec`` on the worker, cancelling the run in progress (latest wins)."""
        if spec.study is None:
            if len({p for p, *_ in spec.axes}) != len(spec.axes):
                raise ValueError("Sweep two parameters: pick two different parameters")
            spec.sweep_arguments(self._max_points)  # a bad range is refused here at once
        with self._lock:
            if self._closed:
                return
            if self._cancel is not None:
                self._cancel.set()
            cancel = self._cancel = threading.Event()
            self._wanted = spec
            if self._worker is None:
                self._worker = LatestWins(
                    self._process, name=f"recs-explore-{getattr(self.client, 'client_id', '?')}")
            worker = self._worker
        self._show_status(f"Starting the {spec.title} …", "busy")
        worker.submit((spec, cancel, None))

    def parameters_changed(self) -> None:
        """The session's inputs changed: cancel a running sweep and start it again with
        the new parameters (a no-op when nothing runs)."""
        with self._lock:
            spec = self._wanted
            if self._running is None or spec is None or self._closed:
                return
            if self._cancel is not None:
                self._cancel.set()
            cancel = self._cancel = threading.Event()
            worker = self._worker
        worker.submit((spec, cancel, "the inputs changed"))

    def close(self) -> None:
        with self._lock:
            self._closed = True
            if self._cancel is not None:
                self._cancel.set()
            worker = self._worker
        if worker is not None:
            worker.stop()

    # -- callbacks ---------------------------------------------------------------------
    def _show_axes(self) -> None:
        kind = self.kind.value
        count = 0 if kind not in (SWEEP_1, SWEEP_2) else (1 if kind == SWEEP_1 else 2)
        for i, widgets in enumerate(self.axis_widgets):
            for handle in widgets.values():
                handle.visible = i < count

    @_guarded
    def _kind_changed(self, _event) -> None:
        self._show_axes()

    @_guarded
    def _path_changed(self, i: int, _event) -> None:
        path = PATH_OF_LABEL[self.axis_widgets[i]["path"].value]
        start, stop, n = DEFAULT_RANGES[path]
        widgets = self.axis_widgets[i]
        widgets["start"].value, widgets["stop"].value, widgets["n"].value = start, stop, n

    @_guarded
    def _case_changed(self, _event) -> None:
        result = self.result
        if result is not None:
            self._result_case = self.case.value
            self.result_html.content = self._result_html(result, self._rev)

    @_guarded
    def _run_clicked(self, _event) -> None:
        try:
            spec = self.spec_from_widgets()
            self.request(spec)
        except ValueError as err:
            self._show_status(f"{err} — the result shown is the last valid one.", "error")

    @_guarded
    def _use_best(self, _event) -> None:
        result = self.result
        if result is None:
            return
        row, _case = best_row(result, self._result_case)
        if row is None:
            self._show_status("No best point to use: no feasible point.", "error")
            return
        changes = {a.path: row[a.path] for a in sweep_of(result).axes}
        self._apply_params(changes)
        self._show_status(f"Loaded the best point into the controls: {_fmt_point(changes)}.",
                          "ok")

    def _export(self, suffix: str) -> None:
        result = self.result
        if result is None:
            return
        for name, text in export_files(result).items():
            if name.endswith(suffix):
                send_download(self.client, name, text.encode("utf-8"))

    @_guarded
    def _export_csv(self, _event) -> None:
        self._export(".csv")

    @_guarded
    def _export_html(self, _event) -> None:
        self._export(".html")

    # -- worker thread -----------------------------------------------------------------
    def _process(self, job) -> None:
        spec, cancel, why = job
        if self._closed or cancel.is_set():
            return
        params = self._params_provider()
        if params is None:
            self._show_status("There are no valid parameters to run with.", "error")
            return
        with self._lock:
            self._running = spec
        try:
            self._run(spec, cancel, params, why)
        finally:
            with self._lock:
                if self._running is spec:
                    self._running = None

    def _run(self, spec: ExploreSpec, cancel: threading.Event, params: Parameters,
             why: str | None) -> None:
        self._set_progress(1.0)

        def queued(n_ahead: int) -> None:
            self._show_status(f"{spec.title}: queued ({n_ahead} ahead) — at most "
                              f"{self._slots.limit} sweeps run at once on this server.",
                              "busy")

        asked = time.perf_counter()
        if not self._slots.acquire(cancel, queued):
            return
        started = time.perf_counter()
        # benchmarks/soak.py reads this line and the one at the end: the wait for a slot,
        # and the runs holding one just after this one took its own (at most the limit)
        timing_logger.debug("explore %s: slot after %.1f ms queued, %d of %d running",
                            getattr(self.client, "client_id", "?"), 1e3 * (started - asked),
                            self._slots.running, self._slots.limit)
        outcome = "failed"
        try:
            note = f" (restarted: {why})" if why else ""
            self._show_status(f"Running the {spec.title}{note} …", "busy")
            last = [0.0]

            def progress(done: int, total: int) -> None:
                now = time.perf_counter()
                if done == total or now - last[0] > 0.1:
                    last[0] = now
                    self._set_progress(max(2.0, 100.0 * done / max(total, 1)))

            try:
                with background():  # the live sliders of every session come first
                    if spec.study is None:
                        axes, options = spec.sweep_arguments(self._max_points)
                        result = run_sweep(axes, params, progress=progress, cancel=cancel,
                                           **options)
                    else:
                        result = run_study(spec.study, params, progress=progress,
                                           cancel=cancel, max_points=self._max_points)
            except SweepCancelled as err:
                outcome = "cancelled"
                if not self._closed:
                    self._show_status(f"{spec.title}: cancelled after {err.done} of "
                                      f"{err.total} points; the result shown is the last "
                                      "one.", "warn")
                return
            except (ValueError, KeyError) as err:
                self._set_progress(None)
                self._show_status(f"{_budget_message(err, self._max_points)} — the result "
                                  "shown is the last valid one.", "error")
                return
            outcome = "done"
        finally:
            self._slots.release()
            timing_logger.debug("explore %s: %s %s in %.1f ms",
                                getattr(self.client, "client_id", "?"), spec.title, outcome,
                                1e3 * (time.perf_counter() - started))
        elapsed = time.perf_counter() - started
        if cancel.is_set() or self._closed:
            return
        with self._lock:
            self._rev += 1
            rev = self._rev
            self._result = result
            self._result_case = spec.case
        figure = explore_figure(result, rev)
        content = self._result_html(result, rev)
        with self.client.atomic():
            self._set_progress(100.0)
            self._show_status(f"{spec.title}: done in {elapsed:.1f} s for the current "
                              "parameters" + (f" (restarted: {why})" if why else "") + ".",
                              "ok")
            self.result_html.content = content
            if self._plot is None:
                with self.tab:
                    self._plot = self._gui.add_plotly(figure, aspect=PLOT_ASPECT)
            else:
                self._plot.figure = figure
            self.use_best.disabled = best_row(result, spec.case)[0] is None
            self.export_csv.disabled = False
            self.export_html.disabled = False

    def _result_html(self, result, rev: int) -> str:
        return (f"<div class='{RESULT_CLASS}' data-rev='{rev}' style='font-size:12px;"
                f"padding:0 8px 4px 8px'>{html.escape(result_line(result, self._result_case))}"
                "</div>")

    def _set_progress(self, value: float | None) -> None:
        if value is None:
            self.progress.visible = False
            return
        self.progress.value = float(min(100.0, max(0.0, value)))
        self.progress.animated = value < 100.0
        self.progress.visible = True

    def _show_status(self, message: str, kind: str) -> None:
        self.status.show(message, kind)
