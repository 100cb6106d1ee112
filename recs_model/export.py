"""Exports: one CSV per case, a summary CSV, the parameters as JSON, the plots as HTML.

Each writer has a pure ``*_text`` twin that returns the file's content, so the dashboard
hands out byte-for-byte what ``recs export`` writes for the same parameters.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from .cases import CaseResult, CaseTable
from .params import Parameters

CASE_COLUMNS = (
    ("time_s", lambda s: s.time_s),
    ("v_ref_mps", lambda s: s.v_ref_mps),
    ("a_ref_mps2", lambda s: s.a_ref_mps2),
    ("v_mps", lambda s: s.v_mps),
    ("position_m", lambda s: s.position_m),
    ("omega_front_rad_s", lambda s: s.omega_front_rad_s),
    ("omega_rear_rad_s", lambda s: s.omega_rear_rad_s),
    ("slip_front", lambda s: s.slip_front),
    ("slip_rear", lambda s: s.slip_rear),
    ("f_front_n", lambda s: s.force_front_n),
    ("f_rear_n", lambda s: s.force_rear_n),
    ("t_front_nm", lambda s: s.torque_front_nm),
    ("t_rear_nm", lambda s: s.torque_rear_nm),
    ("p_front_w", lambda s: s.power_front_w),
    ("p_rear_w", lambda s: s.power_rear_w),
    ("p_in_w", lambda s: s.power_w),
    ("energy_j", lambda s: s.energy_curve_j),
    ("copper_loss_j", lambda s: s.states[:, 6]),
    ("slip_loss_j", lambda s: s.states[:, 7]),
    ("resistance_loss_j", lambda s: s.states[:, 8]),
)
"""Per-case CSV columns (forces and torques per wheel, powers summed over the axle)."""

SUMMARY_COLUMNS = ("case", "k", "trajectory", "t1_s", "distance_m", "energy_kws",
                   "sim_energy_kws", "sim_distance_m", "gain_percent", "copper_loss_kws",
                   "slip_loss_kws", "resistance_loss_kws", "max_deceleration_mps2",
                   "paper_t1_s", "paper_sim_energy_kws")


def _fmt(value) -> str:
    if isinstance(value, str):
        return value
    return format(float(value), ".10g")


def case_csv_text(case: CaseResult) -> str:
    """Every sample of one case's simulation as CSV (header + one row per step)."""
    columns = [fn(case.sim) for _, fn in CASE_COLUMNS]
    data = np.column_stack(columns)
    buf = io.StringIO()
    buf.write(",".join(name for name, _ in CASE_COLUMNS) + "\n")
    np.savetxt(buf, data, fmt="%.10g", delimiter=",")
    return buf.getvalue()


def summary_csv_text(table: CaseTable) -> str:
    """One row per case with the Table III–IV quantities (energies in kWs)."""
    lines = [",".join(SUMMARY_COLUMNS)]
    for case in table.cases:
        row = case.to_dict()
        lines.append(",".join(_fmt(row[col]) for col in SUMMARY_COLUMNS))
    return "\n".join(lines) + "\n"


def parameters_json_text(params: Parameters) -> str:
    """Every parameter as JSON; ``--config`` of this file reproduces the run."""
    return params.model_dump_json(indent=2) + "\n"


def plots_html_text(table: CaseTable) -> str:
    """All plots in one self-contained HTML page (plotly.js embedded, works offline)."""
    from .figures import dashboard_figure

    # a fixed div id: equal inputs give byte-equal files (plotly picks a random one)
    return dashboard_figure(table).to_html(include_plotlyjs=True, full_html=True,
                                           div_id="recs-plots")


def export_files(table: CaseTable, include_html: bool = True) -> dict[str, str]:
    """File name to content of a full export of ``table``."""
    files = {f"case_{case.name}.csv": case_csv_text(case) for case in table.cases}
    files["summary.csv"] = summary_csv_text(table)
    files["parameters.json"] = parameters_json_text(table.params)
    if include_html:
        files["plots.html"] = plots_html_text(table)
    return files


def write_export(table: CaseTable, out_dir: str | Path) -> list[Path]:
    """Write :func:`export_files` into ``out_dir`` (created if missing); return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in export_files(table).items():
        path = out / name
        path.write_text(text, encoding="utf-8", newline="")
        paths.append(path)
    return paths


def export_zip_bytes(table: CaseTable, include_html: bool = False) -> bytes:
    """The export as one zip archive (fixed timestamps, so equal inputs give equal bytes)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, text in export_files(table, include_html=include_html).items():
            info = zipfile.ZipInfo(name, date_time=(2014, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, text.encode("utf-8"))
    return buf.getvalue()
