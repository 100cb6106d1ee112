"""The results of one session: the A–F table and the plots, and the plots' time cursor.

The figures are :mod:`recs_model.figures`' (decimated for display); this module only adds
presentation: the time-cursor line, a ``meta`` tag that names each plot and the update it
belongs to, and the table's HTML.

Time cursor
-----------
A playback cursor in plotly means a vertical line shape at the playback time. Resending
the figures to move it is far too heavy: the six figures are ~60 kB of JSON and a full
``Plotly.react`` each (10–20 ms per plot in this environment), 25 times a second; even
``Plotly.relayout`` of just the shape costs 10–40 ms per plot, as it re-runs the figure's
defaults. Instead each time-series figure carries the cursor as its first shape, placed
at the playback time when the figure is built, and the playback thread moves it ~8 times
a second with a ~400-byte script that shifts that one SVG path (:func:`cursor_script`,
~0.1 ms per plot). viser 1.1 has no public call to run a script, so :func:`run_script`
uses the message viser itself uses to ship plotly.js; if a future viser lacks it, the
cursor simply stays where the last figure put it.
"""

from __future__ import annotations

import html
from collections.abc import Iterable

import orjson

from recs_model import CaseTable
from recs_model import figures as rf

DISPLAY_POINTS = 150
"""Samples per trace sent to the browser (the exports keep every step)."""

PLOT_KINDS = ("energy_bar", "velocity", "force_front", "force_rear", "power", "energy")
TIME_PLOTS = frozenset(PLOT_KINDS) - {"energy_bar"}
PLOT_CONFIG = {"displaylogo": False, "modeBarButtonsToRemove": ["select2d", "lasso2d"]}
PLOT_ASPECT = 0.58


def build_figure(kind: str, table: CaseTable, visible: Iterable[str], rev: int,
                 cursor_s: float = 0.0):
    """One plotly figure of ``table`` for the cases ``visible``.

    Parameters
    ----------
    kind : str
        One of :data:`PLOT_KINDS`.
    rev : int
        Update counter, stored in ``layout.meta`` so that a test or benchmark can tell
        when the browser has drawn this update.
    cursor_s : float
        Playback time at which the time cursor is drawn [s].
    """
    cases = list(visible)
    if kind == "energy_bar":
        spec = rf.energy_bar_spec(table, cases)
    elif kind == "velocity":
        spec = rf.velocity_spec(table, cases, DISPLAY_POINTS)
    elif kind in ("force_front", "force_rear"):
        spec = rf.force_spec(table, kind.split("_")[1], cases, DISPLAY_POINTS)
    elif kind == "power":
        spec = rf.power_spec(table, cases, DISPLAY_POINTS)
    elif kind == "energy":
        spec = rf.energy_curve_spec(table, cases, DISPLAY_POINTS)
    else:
        raise ValueError(f"unknown plot {kind!r}")
    meta = {"recs": kind, "rev": rev, "cursor": kind in TIME_PLOTS}
    layout = {"meta": meta, "margin": {"l": 56, "r": 12, "t": 44, "b": 40},
              "legend": {"orientation": "h", "yanchor": "bottom", "y": 1.0, "xanchor": "right",
                         "x": 1.0, "font": {"size": 10}},
              "title": {"font": {"size": 14}, "x": 0.02, "xanchor": "left"}}
    if kind == "velocity":
        # The dashed references share their case's colour; one legend entry per case.
        for trace in spec["data"]:
            if trace["name"].endswith(" reference"):
                trace["showlegend"] = False
        layout["title"]["text"] = "Velocity (dashed: reference)"
    if kind in TIME_PLOTS:
        layout["shapes"] = [{
            "type": "line", "xref": "x", "yref": "paper", "x0": cursor_s, "x1": cursor_s,
            "y0": 0.0, "y1": 1.0, "line": {"color": "rgba(20, 20, 20, 0.55)", "width": 1.5,
                                           "dash": "dot"}}]
        # One legend is enough: the colours are the same in every plot and the table.
        layout["showlegend"] = kind == "velocity"
    rf.merge(spec["layout"], layout)
    spec["config"] = PLOT_CONFIG
    return FigureJson(spec)


class FigureJson:
    """A plotly figure as its JSON dict, for viser's plotly handle.

    viser only calls ``to_json()`` on what it is given. Building a ``go.Figure`` from the
    dict deep-copies it and serialising it walks it again, and passing ``config`` to
    ``add_plotly`` makes viser parse and re-dump the JSON: together ~25 ms per update for
    six plots. Here the config rides in the figure dict (where viser would merge it) and
    the dict goes straight to orjson.
    """

    __slots__ = ("spec",)

    def __init__(self, spec: dict) -> None:
        self.spec = spec

    def to_json(self) -> str:
        """The figure (data, layout, config) as plotly JSON."""
        return orjson.dumps(self.spec, option=orjson.OPT_SERIALIZE_NUMPY).decode()

    def to_figure(self):
        """A ``go.Figure`` of the same spec (for inspection and tests)."""
        return rf.to_figure({k: v for k, v in self.spec.items() if k != "config"})


def cursor_script(time_s: float) -> str:
    """JavaScript that moves the time cursor of every RECS time plot to ``time_s``.

    It shifts the cursor's SVG path sideways by the pixel distance between ``time_s``
    and the time the figure drew it at (``shapes[0].x0``), using plotly's axis
    conversion ``l2p``. That costs ~0.1 ms per plot, where ``Plotly.relayout`` of the
    shape costs 10–40 ms (it re-runs the figure's defaults), too much at 8 Hz. A
    figure update redraws the path at the new figure's own cursor time.
    """
    return (
        "(function(t){var els=document.querySelectorAll('.js-plotly-plot');"
        "for(var i=0;i<els.length;i++){var el=els[i],m=el.layout&&el.layout.meta,"
        "fl=el._fullLayout;if(!m||m.cursor!==true||!fl||!fl.xaxis)continue;"
        "var p=el.querySelector('.shapelayer path');if(!p)continue;"
        "var xa=fl.xaxis,dx=xa.l2p(t)-xa.l2p(el.layout.shapes[0].x0);"
        "if(isFinite(dx))p.setAttribute('transform','translate('+dx.toFixed(1)+',0)');}})"
        f"({float(time_s):.4f});")


def run_script(gui, source: str) -> bool:
    """Run ``source`` in the browser of ``gui``'s client; False if viser cannot.

    Uses viser's ``RunJavascriptMessage`` (see the module docstring for why).
    """
    try:
        from viser._messages import RunJavascriptMessage

        gui._websock_interface.queue_message(RunJavascriptMessage(source=source))
    except (ImportError, AttributeError):  # pragma: no cover - other viser versions
        return False
    return True


def _fmt(value: float, digits: int) -> str:
    return f"{value:.{digits}f}"


def table_html(table: CaseTable, visible: Iterable[str], rev: int) -> str:
    """The A–F comparison as an HTML table (rows of hidden cases dimmed).

    Columns: k, t1 [s], distance of the reference and of the simulation [m], energy
    along the reference on the loss model, simulated energy [kWs], gain over A [%];
    motor warnings are listed under the table.
    """
    shown = set(visible)
    head = ("<tr><th>case</th><th>k</th><th>t1 [s]</th><th>X ref [m]</th>"
            "<th>X sim [m]</th><th>W ref [kWs]</th><th>W sim [kWs]</th>"
            "<th>gain [%]</th><th>warn.</th></tr>")
    rows = []
    notes = []
    for case in table.cases:
        d = case.to_dict()
        color = rf.CASE_COLORS[case.name]
        style = "" if case.name in shown else " style='opacity:0.4'"
        warn = (f"<span title='{html.escape('; '.join(case.warnings), quote=True)}'>"
                f"⚠ {len(case.warnings)}</span>") if case.warnings else "–"
        rows.append(
            f"<tr data-case='{case.name}'{style}>"
            f"<td><span style='display:inline-block;width:10px;height:10px;"
            f"border-radius:2px;background:{color};margin-right:5px'></span>"
            f"<b>{case.name}</b></td>"
            f"<td>{_fmt(d['k'], 3)}</td><td>{_fmt(d['t1_s'], 2)}</td>"
            f"<td>{_fmt(d['distance_m'], 2)}</td><td>{_fmt(d['sim_distance_m'], 2)}</td>"
            f"<td>{_fmt(d['energy_kws'], 2)}</td><td><b>{_fmt(d['sim_energy_kws'], 2)}</b></td>"
            f"<td>{d['gain_percent']:+.2f}</td><td>{warn}</td></tr>")
        notes.extend(f"<li><b>{case.name}</b>: {html.escape(w)}</li>" for w in case.warnings)
    cell = "padding:3px 5px;text-align:right;border-bottom:1px solid #e3e5e8"
    warnings = (f"<ul style='margin:6px 0 0 0;padding-left:18px;font-size:11px;"
                f"color:#8a5a00'>{''.join(notes)}</ul>") if notes else ""
    return (
        f"<div class='recs-table' data-rev='{rev}' style='font-size:12px;"
        "font-variant-numeric:tabular-nums;padding:0 8px 4px 8px'>"
        f"<div style='margin-bottom:4px;color:#555'>kopt = {table.k_opt:.4f} · "
        "W ref: along the reference on the loss model (eq. 14) · W sim: closed loop</div>"
        f"<style>.recs-table td,.recs-table th{{{cell}}}"
        ".recs-table th{font-weight:600;color:#333;background:#f4f5f7}"
        ".recs-table td:first-child,.recs-table th:first-child{text-align:left}</style>"
        "<table style='border-collapse:collapse;width:100%'>"
        f"<thead>{head}</thead><tbody>{''.join(rows)}</tbody></table>{warnings}</div>")


def status_html(message: str, kind: str = "ok") -> str:
    """A one-line status box: ``kind`` is ``"ok"``, ``"busy"`` or ``"error"``."""
    colors = {"ok": ("#e9f6ec", "#1e6b34", "#b9dfc3"),
              "busy": ("#eef2fb", "#294a8f", "#c6d3f0"),
              "error": ("#fdecea", "#9b1c1c", "#f2b8b5")}
    background, text, border = colors[kind]
    return (f"<div class='recs-status recs-status-{kind}' role='status' "
            f"style='margin:2px 8px 6px 8px;padding:6px 8px;border-radius:6px;"
            f"font-size:12px;line-height:1.35;background:{background};color:{text};"
            f"border:1px solid {border}'>{html.escape(message)}</div>")


def build_figures(table: CaseTable, visible: Iterable[str], rev: int,
                  cursor_s: float = 0.0) -> dict:
    """Every plot of :data:`PLOT_KINDS` for one update (see :func:`build_figure`)."""
    visible = tuple(visible)
    return {kind: build_figure(kind, table, visible, rev, cursor_s) for kind in PLOT_KINDS}


class ResultViews:
    """The table and the six plots of one session.

    Parameters
    ----------
    gui : viser.GuiApi
        ``client.gui``.
    container : viser container handle
        Where the table and plots go (a tab of the results panel).
    table, visible, rev
        First update to show in the table.

    Notes
    -----
    The plots are added separately (:meth:`add_plots`) so that the session can send
    the controls and the table first: the first plot makes viser ship plotly.js
    (~4.6 MB to evaluate), and the 3D scene is sent in between.
    """

    def __init__(self, gui, container, table: CaseTable, visible: Iterable[str],
                 rev: int) -> None:
        self._gui = gui
        self._container = container
        with container:
            self.table = gui.add_html(table_html(table, visible, rev))
        self.plots: dict = {}
        self._cursor_ok = True

    def add_plots(self, figures: dict) -> None:
        """Create the plots, showing ``figures`` (from :func:`build_figures`)."""
        with self._container:
            for kind in PLOT_KINDS:
                self.plots[kind] = self._gui.add_plotly(figures[kind], aspect=PLOT_ASPECT)

    def prepare(self, table: CaseTable, visible: Iterable[str], rev: int,
                cursor_s: float) -> tuple[str, dict]:
        """Build the table HTML and the figures of update ``rev`` (nothing is sent)."""
        visible = tuple(visible)
        return table_html(table, visible, rev), build_figures(table, visible, rev, cursor_s)

    def apply(self, prepared: tuple[str, dict]) -> None:
        """Send what :meth:`prepare` built."""
        content, figures = prepared
        self.table.content = content
        for kind, fig in figures.items():
            if kind in self.plots:
                self.plots[kind].figure = fig

    def show(self, table: CaseTable, visible: Iterable[str], rev: int, cursor_s: float) -> None:
        """Draw ``table`` for the ``visible`` cases as update number ``rev``."""
        self.apply(self.prepare(table, visible, rev, cursor_s))

    def move_cursor(self, time_s: float) -> None:
        """Move the plots' time cursor to ``time_s`` (cheap; see the module docstring)."""
        if self._cursor_ok and self.plots:
            self._cursor_ok = run_script(self._gui, cursor_script(time_s))
