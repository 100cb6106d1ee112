"""Plotly figures of a :class:`~recs_model.cases.CaseTable` (pure functions, no physics).

Units at this edge are the ones engineers read: km/h, N, kW, kWs. Every figure uses the
same colour per case (:data:`CASE_COLORS`). Traces are decimated to at most
``max_points`` samples for display; the results keep full resolution for export.

Each figure is first built as a plain plotly JSON dict (``*_spec``) and only then
wrapped in a ``go.Figure`` without plotly's per-property validation: validating and
deep-copying the template cost ~20 ms a figure, which a live dashboard redrawing six of
them on every slider step cannot afford. The dicts use only documented plotly
attributes, so the result is the same figure.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Callable, Iterable

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio

from .cases import PAPER_SIM_ENERGY_KWS, CaseTable
from .units import KMH_PER_MPS, j_to_kws

CASE_COLORS = {"A": "#636efa", "B": "#00cc96", "C": "#ab63fa", "D": "#ef553b",
               "E": "#ffa15a", "F": "#19d3f3"}
"""One colour per case, shared by every plot and by the dashboard's 3D vehicles."""

CASE_LABELS = {"A": "A (k base, traj. 1, conventional)", "B": "B (k base, traj. 2)",
               "C": "C (k base, traj. 3)", "D": "D (kopt, traj. 1)",
               "E": "E (kopt, traj. 2, proposed 1)", "F": "F (kopt, traj. 3, proposed 2)"}

DEFAULT_MAX_POINTS = 300

_TEMPLATE: dict | None = None


def _template() -> dict:
    """The layout part of plotly's ``plotly_white`` template (resolved once, copied)."""
    global _TEMPLATE
    if _TEMPLATE is None:
        _TEMPLATE = {"layout": pio.templates["plotly_white"].layout.to_plotly_json()}
    return copy.deepcopy(_TEMPLATE)


@functools.lru_cache(maxsize=256)
def decimate_indices(n: int, max_points: int) -> np.ndarray:
    """Evenly spaced sample indices, first and last included, at most ``max_points``.

    Cached (read-only result): every trace of every figure of an update asks for it.
    """
    if n <= max_points:
        idx = np.arange(n)
    else:
        idx = np.unique(np.linspace(0, n - 1, max_points).round().astype(int))
    idx.flags.writeable = False
    return idx


def _layout(title: str, x_title: str, y_title: str, height: int = 320) -> dict:
    return {"title": {"text": title}, "height": height,
            "margin": {"l": 60, "r": 20, "t": 40, "b": 40},
            "legend": {"orientation": "h", "y": -0.25}, "template": _template(),
            "xaxis": {"title": {"text": x_title}}, "yaxis": {"title": {"text": y_title}}}


def _selected(table: CaseTable, cases: Iterable[str] | None):
    names = set(cases) if cases is not None else None
    return [c for c in table.cases if names is None or c.name in names]


def _series_spec(table, cases, max_points, title, y_title, series) -> dict:
    traces = []
    for case in _selected(table, cases):
        idx = decimate_indices(len(case.sim.time_s), max_points)
        t = case.sim.time_s[idx].tolist()
        for suffix, values, dash in series(case):
            traces.append({"type": "scatter", "x": t, "y": values[idx].tolist(),
                           "mode": "lines", "name": f"{case.name}{suffix}",
                           "legendgroup": case.name,
                           "line": {"color": CASE_COLORS[case.name], "dash": dash}})
    return {"data": traces, "layout": _layout(title, "time [s]", y_title)}


def velocity_spec(table: CaseTable, cases: Iterable[str] | None = None,
                  max_points: int = DEFAULT_MAX_POINTS) -> dict:
    """Reference (dashed) and simulated (solid) speed [km/h] against time, as a dict."""
    return _series_spec(
        table, cases, max_points, "Velocity", "speed [km/h]",
        lambda c: [(" reference", c.sim.v_ref_mps * KMH_PER_MPS, "dash"),
                   ("", c.sim.v_mps * KMH_PER_MPS, "solid")])


def force_spec(table: CaseTable, axle: str = "front", cases: Iterable[str] | None = None,
               max_points: int = DEFAULT_MAX_POINTS) -> dict:
    """Tire force of one wheel on the ``axle`` ("front" or "rear") [N], as a dict."""
    if axle not in ("front", "rear"):
        raise ValueError(f"axle: must be 'front' or 'rear', not {axle!r}")
    attr = f"force_{axle}_n"
    return _series_spec(table, cases, max_points, f"{axle.capitalize()} force (per wheel)",
                        "force [N]", lambda c: [("", getattr(c.sim, attr), "solid")])


def power_spec(table: CaseTable, cases: Iterable[str] | None = None,
               max_points: int = DEFAULT_MAX_POINTS) -> dict:
    """Total inverter input power Pin [kW] (negative: regenerating), as a dict."""
    return _series_spec(table, cases, max_points, "Inverter input power", "Pin [kW]",
                        lambda c: [("", c.sim.power_w / 1e3, "solid")])


def energy_curve_spec(table: CaseTable, cases: Iterable[str] | None = None,
                      max_points: int = DEFAULT_MAX_POINTS) -> dict:
    """Cumulative regenerated energy −∫Pin dt [kWs], as a dict."""
    return _series_spec(table, cases, max_points, "Regenerated energy", "energy [kWs]",
                        lambda c: [("", j_to_kws(c.sim.energy_curve_j), "solid")])


def energy_bar_spec(table: CaseTable, cases: Iterable[str] | None = None,
                    show_paper: bool = True) -> dict:
    """Simulated energy per case [kWs], with the gain over A and the paper's values."""
    selected = _selected(table, cases)
    names = [c.name for c in selected]
    energy = [j_to_kws(c.sim.energy_j) for c in selected]
    traces = [{"type": "bar", "x": names, "y": energy, "name": "simulated",
               "marker": {"color": [CASE_COLORS[n] for n in names]},
               "text": [f"{e:.2f} kWs<br>{c.gain_percent:+.1f} %"
                        for e, c in zip(energy, selected, strict=True)],
               "textposition": "outside", "cliponaxis": False}]
    if show_paper:
        traces.append({"type": "scatter", "x": names,
                       "y": [PAPER_SIM_ENERGY_KWS[n] for n in names], "mode": "markers",
                       "name": "paper, Table IV",
                       "marker": {"symbol": "line-ew-open", "size": 28, "color": "black"}})
    layout = _layout("Regenerated energy, gain over A", "case", "energy [kWs]")
    layout["yaxis"]["range"] = [0, 1.18 * max([*energy, 1e-9])]
    return {"data": traces, "layout": layout}


def merge(base: dict, extra: dict) -> dict:
    """Merge ``extra`` into ``base`` in place, recursing into dicts (like update_layout)."""
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            merge(base[key], value)
        else:
            base[key] = value
    return base


def to_figure(spec: dict) -> go.Figure:
    """Wrap a figure dict in a ``go.Figure`` without re-validating it."""
    return go.Figure(spec, skip_invalid=False, _validate=False)


def velocity_figure(table, cases=None, max_points=DEFAULT_MAX_POINTS) -> go.Figure:
    """:func:`velocity_spec` as a figure."""
    return to_figure(velocity_spec(table, cases, max_points))


def force_figure(table, axle="front", cases=None, max_points=DEFAULT_MAX_POINTS) -> go.Figure:
    """:func:`force_spec` as a figure."""
    return to_figure(force_spec(table, axle, cases, max_points))


def power_figure(table, cases=None, max_points=DEFAULT_MAX_POINTS) -> go.Figure:
    """:func:`power_spec` as a figure."""
    return to_figure(power_spec(table, cases, max_points))


def energy_curve_figure(table, cases=None, max_points=DEFAULT_MAX_POINTS) -> go.Figure:
    """:func:`energy_curve_spec` as a figure."""
    return to_figure(energy_curve_spec(table, cases, max_points))


def energy_bar_figure(table, cases=None, show_paper=True) -> go.Figure:
    """:func:`energy_bar_spec` as a figure."""
    return to_figure(energy_bar_spec(table, cases, show_paper))


def dashboard_figure(table: CaseTable, cases: Iterable[str] | None = None,
                     max_points: int = DEFAULT_MAX_POINTS) -> go.Figure:
    """All plots of the comparison in one figure (Fig. 7 and Table IV), for reports."""
    parts = [velocity_spec(table, cases, max_points),
             force_spec(table, "front", cases, max_points),
             force_spec(table, "rear", cases, max_points),
             power_spec(table, cases, max_points),
             energy_curve_spec(table, cases, max_points),
             energy_bar_spec(table, cases)]
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=3, cols=2,
                        subplot_titles=[p["layout"]["title"]["text"] for p in parts],
                        vertical_spacing=0.09)
    for i, part in enumerate(parts):
        row, col = divmod(i, 2)
        for trace in part["data"]:
            trace = dict(trace, showlegend=(i == 0 or (i == 5 and trace["type"] == "scatter")))
            fig.add_trace(trace, row=row + 1, col=col + 1)
        fig.update_yaxes(title_text=part["layout"]["yaxis"]["title"]["text"], row=row + 1,
                         col=col + 1)
        fig.update_xaxes(title_text=part["layout"]["xaxis"]["title"]["text"], row=row + 1,
                         col=col + 1)
    fig.update_layout(height=1000, template="plotly_white",
                      title=f"RECS cases A–F (kopt = {table.k_opt:.3f})")
    return fig


FIGURES: dict[str, Callable[[CaseTable], go.Figure]] = {
    "dashboard": dashboard_figure,
    "velocity": velocity_figure,
    "force_front": lambda t: force_figure(t, "front"),
    "force_rear": lambda t: force_figure(t, "rear"),
    "power": power_figure,
    "energy": energy_curve_figure,
    "energy_bar": energy_bar_figure,
}
"""Figure builders by name, as used by :meth:`CaseTable.plot` and the exports."""
