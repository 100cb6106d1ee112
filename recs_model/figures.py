"""Plotly figures of a :class:`~recs_model.cases.CaseTable` (pure functions, no physics).

Units at this edge are the ones engineers read: km/h, kN or N, kW, kWs. Every figure
uses the same colour per case (:data:`CASE_COLORS`). Traces are decimated to at most
``max_points`` samples for display; the results keep full resolution for export.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from .cases import PAPER_SIM_ENERGY_KWS, CaseTable
from .units import KMH_PER_MPS, j_to_kws

CASE_COLORS = {"A": "#636efa", "B": "#00cc96", "C": "#ab63fa", "D": "#ef553b",
               "E": "#ffa15a", "F": "#19d3f3"}
"""One colour per case, shared by every plot and by the dashboard's 3D vehicles."""

CASE_LABELS = {"A": "A (k base, traj. 1, conventional)", "B": "B (k base, traj. 2)",
               "C": "C (k base, traj. 3)", "D": "D (kopt, traj. 1)",
               "E": "E (kopt, traj. 2, proposed 1)", "F": "F (kopt, traj. 3, proposed 2)"}

DEFAULT_MAX_POINTS = 300


def decimate_indices(n: int, max_points: int) -> np.ndarray:
    """Evenly spaced sample indices, first and last included, at most ``max_points``."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max_points).round().astype(int))


def _layout(fig: go.Figure, title: str, y_title: str, height: int = 320) -> go.Figure:
    fig.update_layout(title=title, height=height, margin=dict(l=60, r=20, t=40, b=40),
                      legend=dict(orientation="h", y=-0.25), template="plotly_white",
                      xaxis_title="time [s]", yaxis_title=y_title)
    return fig


def _selected(table: CaseTable, cases: Iterable[str] | None):
    names = set(cases) if cases is not None else None
    return [c for c in table.cases if names is None or c.name in names]


def _series_figure(table, cases, max_points, title, y_title, series) -> go.Figure:
    fig = go.Figure()
    for case in _selected(table, cases):
        idx = decimate_indices(len(case.sim.time_s), max_points)
        t = case.sim.time_s[idx]
        for suffix, values, dash in series(case):
            fig.add_trace(go.Scatter(
                x=t, y=values[idx], mode="lines", name=f"{case.name}{suffix}",
                legendgroup=case.name, line=dict(color=CASE_COLORS[case.name], dash=dash)))
    return _layout(fig, title, y_title)


def velocity_figure(table: CaseTable, cases: Iterable[str] | None = None,
                    max_points: int = DEFAULT_MAX_POINTS) -> go.Figure:
    """Reference (dashed) and simulated (solid) speed [km/h] against time."""
    return _series_figure(
        table, cases, max_points, "Velocity", "speed [km/h]",
        lambda c: [(" reference", c.sim.v_ref_mps * KMH_PER_MPS, "dash"),
                   ("", c.sim.v_mps * KMH_PER_MPS, "solid")])


def force_figure(table: CaseTable, axle: str = "front", cases: Iterable[str] | None = None,
                 max_points: int = DEFAULT_MAX_POINTS) -> go.Figure:
    """Tire force of one wheel on the ``axle`` ("front" or "rear") [N] against time."""
    if axle not in ("front", "rear"):
        raise ValueError(f"axle: must be 'front' or 'rear', not {axle!r}")
    attr = f"force_{axle}_n"
    return _series_figure(table, cases, max_points, f"{axle.capitalize()} force (per wheel)",
                          "force [N]", lambda c: [("", getattr(c.sim, attr), "solid")])


def power_figure(table: CaseTable, cases: Iterable[str] | None = None,
                 max_points: int = DEFAULT_MAX_POINTS) -> go.Figure:
    """Total inverter input power Pin [kW] (negative: regenerating) against time."""
    return _series_figure(table, cases, max_points, "Inverter input power", "Pin [kW]",
                          lambda c: [("", c.sim.power_w / 1e3, "solid")])


def energy_curve_figure(table: CaseTable, cases: Iterable[str] | None = None,
                        max_points: int = DEFAULT_MAX_POINTS) -> go.Figure:
    """Cumulative regenerated energy −∫Pin dt [kWs] against time."""
    return _series_figure(table, cases, max_points, "Regenerated energy", "energy [kWs]",
                          lambda c: [("", j_to_kws(c.sim.energy_curve_j), "solid")])


def energy_bar_figure(table: CaseTable, cases: Iterable[str] | None = None,
                      show_paper: bool = True) -> go.Figure:
    """Simulated energy per case [kWs], with the gain over A and the paper's values."""
    selected = _selected(table, cases)
    names = [c.name for c in selected]
    energy = [j_to_kws(c.sim.energy_j) for c in selected]
    fig = go.Figure(go.Bar(
        x=names, y=energy, name="simulated", marker_color=[CASE_COLORS[n] for n in names],
        text=[f"{e:.2f} kWs<br>{c.gain_percent:+.1f} %" for e, c in zip(energy, selected,
                                                                        strict=True)],
        textposition="outside", cliponaxis=False))
    if show_paper:
        fig.add_trace(go.Scatter(x=names, y=[PAPER_SIM_ENERGY_KWS[n] for n in names],
                                 mode="markers", name="paper, Table IV",
                                 marker=dict(symbol="line-ew-open", size=28, color="black")))
    fig.update_layout(title="Regenerated energy, gain over A", height=320,
                      margin=dict(l=60, r=20, t=40, b=40), template="plotly_white",
                      yaxis_title="energy [kWs]", xaxis_title="case",
                      legend=dict(orientation="h", y=-0.25))
    top = max([*energy, 1e-9])
    fig.update_yaxes(range=[0, 1.18 * top])
    return fig


def dashboard_figure(table: CaseTable, cases: Iterable[str] | None = None,
                     max_points: int = DEFAULT_MAX_POINTS) -> go.Figure:
    """All plots of the comparison in one figure (Fig. 7 and Table IV), for reports."""
    parts = [velocity_figure(table, cases, max_points),
             force_figure(table, "front", cases, max_points),
             force_figure(table, "rear", cases, max_points),
             power_figure(table, cases, max_points),
             energy_curve_figure(table, cases, max_points),
             energy_bar_figure(table, cases)]
    fig = make_subplots(rows=3, cols=2, subplot_titles=[p.layout.title.text for p in parts],
                        vertical_spacing=0.09)
    y_titles = ["speed [km/h]", "force [N]", "force [N]", "Pin [kW]", "energy [kWs]",
                "energy [kWs]"]
    for i, part in enumerate(parts):
        row, col = divmod(i, 2)
        for trace in part.data:
            trace.showlegend = i == 0 or (i == 5 and trace.type == "scatter")
            fig.add_trace(trace, row=row + 1, col=col + 1)
        fig.update_yaxes(title_text=y_titles[i], row=row + 1, col=col + 1)
        fig.update_xaxes(title_text="case" if i == 5 else "time [s]", row=row + 1, col=col + 1)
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
