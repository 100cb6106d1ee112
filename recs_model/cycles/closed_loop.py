"""The closed loop of Fig. 6 over a whole drive cycle: controller, tires and losses as driven.

:mod:`recs_model.cycles` evaluates a cycle on the loss model of eq. (14), no slip and a
perfect tracking of the speed trace. Here the same compiled closed loop as the paper's
braking runs (:mod:`recs_model.simulation`: feedforward + PI speed controller, the split
by k, motor envelope, grip reallocation, friction blending, Magic Formula tires) follows
the trace instead, so that the tire slip loss and the cost of tracking it show over a
whole cycle.

The reference is *tabulated*: V*(t) linear between given samples (the cycle's, or the
optimal strategy's per-sample speed), a* the slope of the current interval, jerk 0. Each
interval gets ``ceil(h / dt_s)`` steps (``hold_dt_s`` at standstill), so that the jumps
of a* at the samples fall on step boundaries; after the last sample the reference holds
its speed (standstill for a cycle that ends at rest) for ``simulation.hold_s``, as after
a braking run. The run is recorded sparsely (every :data:`DEFAULT_RECORD_STEP_S` or so,
and at its end); the cumulative energies are exact whatever the stride.

Examples
--------
>>> from recs_model import Parameters
>>> from recs_model.cycles import load_cycle
>>> from recs_model.cycle_loop import simulate_cycle, tracking_rms
>>> params = Parameters()
>>> sim = simulate_cycle(params, load_cycle("udds"), params.k_opt)
>>> rms_mps = tracking_rms(sim)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..engine import _kernel as kern
from ..engine.runner import (
    REFINE_FACTOR,
    SimResult,
    _Packed,
    _result,
    _run_checked,
    parameter_vector,
)
from ..params import Parameters

if TYPE_CHECKING:
    from .energy import DriveCycle

DEFAULT_RECORD_STEP_S = 0.1
"""Time between recorded samples of a closed-loop cycle run [s] (rounded to a whole number
of integrator steps)."""


def reference_steps(params: Parameters, time_s, v_ref_mps) -> np.ndarray:
    """Steps of every interval of a tabulated reference: ``ceil(h / dt_s)``, at least 1.

    An interval at standstill (both samples 0) takes steps of ``hold_dt_s`` instead, as
    the standstill after a braking run does (measured on WLTC, UDDS and US06: the
    energies change by < 2e-10 relative, the slip loss by < 3e-6, against ``dt_s``
    throughout).

    Parameters
    ----------
    params : Parameters
        ``simulation.dt_s`` and ``simulation.hold_dt_s`` are the largest steps [s].
    time_s, v_ref_mps : array_like
        Sample times [s], strictly increasing, and speeds [m/s].

    Returns
    -------
    ndarray of int64, shape (len(time_s) − 1,)
    """
    h = np.diff(np.asarray(time_s, dtype=float))
    v = np.asarray(v_ref_mps, dtype=float)
    still = (v[1:] == 0.0) & (v[:-1] == 0.0)
    dt = np.where(still, params.simulation.hold_dt_s, params.simulation.dt_s)
    return np.maximum(1, np.ceil(h / dt - 1e-9)).astype(np.int64)


def record_stride(params: Parameters, record_step_s: float | None) -> int:
    """Integrator steps between recorded samples for about ``record_step_s`` [s]
    (None or 0: every step, the split first steps included)."""
    if not record_step_s:
        return 1
    return max(1, round(record_step_s / params.simulation.dt_s))


def _check_reference(time_s, v_ref_mps) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(v_ref_mps, dtype=float)
    if t.ndim != 1 or t.shape != v.shape or len(t) < 2:
        raise ValueError("reference: time and speed must be 1-D, of equal length and at "
                         "least two samples")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0.0)):
        raise ValueError("reference: time must be finite and strictly increasing")
    if not np.all(np.isfinite(v)):
        raise ValueError("reference: speeds must be finite")
    return t, v


def _pack_tabulated(runs) -> _Packed:
    """Pack runs ``(params, time_s, v_ref_mps, k, stride)`` for the kernel."""
    n_runs = len(runs)
    p = np.empty((n_runs, kern.N_PARAMS))
    tr = np.zeros((n_runs, len(kern.TRAJECTORY_NAMES)))
    y0 = np.zeros((n_runs, kern.N_STATES))
    n1 = np.zeros(n_runs, dtype=np.int64)
    n2 = np.empty(n_runs, dtype=np.int64)
    hold = np.empty(n_runs)
    start = np.empty(n_runs, dtype=np.int64)
    count = np.empty(n_runs, dtype=np.int64)
    stride = np.empty(n_runs, dtype=np.int64)
    ref_t, ref_v, ref_n = [], [], []
    offset = 0
    for i, (params, t, v, k, every) in enumerate(runs):
        sim = params.simulation
        p[i] = parameter_vector(params, k)
        y0[i, kern.S_V] = v[0]
        y0[i, kern.S_WF] = y0[i, kern.S_WR] = v[0] / params.vehicle.wheel_radius_m
        n2[i] = math.ceil(sim.hold_s / sim.hold_dt_s - 1e-9)
        hold[i] = sim.hold_s
        start[i], count[i], stride[i] = offset, len(t), every
        ref_t.append(t)
        ref_v.append(v)
        ref_n.append(np.append(reference_steps(params, t, v), 0))  # the last sample starts none
        offset += len(t)
    return _Packed(p, tr, y0, n1, n2, hold, np.concatenate(ref_t), np.concatenate(ref_v),
                   np.concatenate(ref_n), start, count, stride)


def simulate_tabulated(runs) -> list[SimResult]:
    """Closed-loop runs on tabulated references, in parallel, energy balance checked.

    Parameters
    ----------
    runs : list of (Parameters, time_s, v_ref_mps, k, record_step_s)
        Per run: the parameters, the reference's sample times [s] and speeds [m/s]
        (linear between them), the distribution ratio k and the time between recorded
        samples [s] (None: every step).

    Returns
    -------
    list of SimResult
        ``trajectory`` is None; a run whose energy balance does not close to
        :data:`~recs_model.simulation.BALANCE_RTOL` is integrated again with finer steps
        (``refinements``), as every run of :mod:`recs_model.simulation`.
    """
    checked = []
    for params, t, v, k, every in runs:
        t, v = _check_reference(t, v)
        checked.append((params, t, v, k, record_stride(params, every)))
    packed = _pack_tabulated(checked)
    _, series, refinements, residual = _run_checked(packed, record=True)
    # a refined run took REFINE_FACTOR ** refinements times more steps between its records
    return [_result(params, None, k, t, y, alg, int(ref), float(res),
                    stride=int(stride) * (REFINE_FACTOR ** int(ref) if stride > 1 else 1))
            for (params, _t, _v, k, _e), stride, (t, y, alg), ref, res
            in zip(checked, packed.stride, series, refinements, residual, strict=True)]


def simulate_cycle(params: Parameters, cycle: DriveCycle, k: float, v_ref_mps=None, *,
                   time_s=None,
                   record_step_s: float | None = DEFAULT_RECORD_STEP_S) -> SimResult:
    """The closed loop of Fig. 6 following a drive cycle, with distribution ratio ``k``.

    Parameters
    ----------
    params : Parameters
        The car; ``simulation.dt_s`` is the largest step [s], ``simulation.hold_s`` the
        time simulated after the last sample [s].
    cycle : DriveCycle
        The cycle; its samples are the reference unless ``v_ref_mps`` is given.
    k : float
        Front–rear distribution ratio in [0, 1].
    v_ref_mps : array_like, optional
        Reference speeds [m/s] at ``time_s`` instead of the cycle's (e.g. the optimal
        strategy's per-sample speed, :attr:`CycleResult.v_optimal_mps`).
    time_s : array_like, optional
        Times of ``v_ref_mps`` [s]; default the cycle's sample times.
    record_step_s : float or None
        About the time between recorded samples [s] (a whole number of steps); None:
        every step.

    Returns
    -------
    SimResult
        Starting at the reference's first speed with freely rolling wheels; the energies
        (``energy_j`` = −∫Pin dt, the losses) are those of the whole run.
    """
    if v_ref_mps is None:
        if time_s is not None:
            raise ValueError("time_s: give it with v_ref_mps only")
        t, v = cycle.time_s, cycle.speed_mps
    else:
        t = cycle.time_s if time_s is None else time_s
        v = v_ref_mps
    return simulate_tabulated([(params, t, v, k, record_step_s)])[0]


def tracking_rms(sim: SimResult, end_s: float | None = None) -> float:
    """RMS of V − V* from the run's start to ``end_s`` [m/s] (default: its end).

    From the state ∫(V − V*)² dt (``tracking_error_sq_m2_s``), exact whatever the record
    stride: read at ``end_s`` (linear between records; a tabulated run records the start
    of its hold, the last reference sample, exactly).
    """
    t = sim.time_s
    end = t[-1] if end_s is None else min(float(end_s), t[-1])
    span = end - t[0]
    if span <= 0.0:
        return 0.0
    sq = float(np.interp(end, t, sim["tracking_error_sq_m2_s"]))
    return math.sqrt(max(sq, 0.0) / span)


@dataclass(frozen=True)
class ClosedLoop:
    """One strategy's closed-loop run on a cycle, summarised.

    Attributes
    ----------
    sim : SimResult
        The run (recorded every :data:`DEFAULT_RECORD_STEP_S` or so).
    distance_m : float
        The cycle's distance [m]: the per-km figures use it, like the loss model's.
    net_j : float
        Net energy drawn at the inverters over the run, ∫Pin dt = −W [J].
    slip_loss_j, friction_loss_j : float
        Tire slip and friction-brake losses over the run [J].
    tracking_rms_mps : float
        RMS of V − V* up to the last reference sample [m/s] (:func:`tracking_rms`).
    """

    sim: SimResult = field(repr=False)
    distance_m: float
    net_j: float
    slip_loss_j: float
    friction_loss_j: float
    tracking_rms_mps: float

    @classmethod
    def from_run(cls, sim: SimResult, distance_m: float, end_s: float) -> ClosedLoop:
        """Summarise ``sim``, a run that followed a reference up to ``end_s`` [s] over a
        cycle of ``distance_m`` [m]."""
        return cls(sim=sim, distance_m=float(distance_m), net_j=-sim.energy_j,
                   slip_loss_j=sim.slip_loss_j, friction_loss_j=sim.friction_loss_j,
                   tracking_rms_mps=tracking_rms(sim, end_s))

    @property
    def net_wh_per_km(self) -> float:
        """Net energy per distance of the cycle [Wh/km]."""
        return self.net_j / 3.6 / self.distance_m

    def speed_on(self, time_s) -> np.ndarray:
        """The closed loop's speed V [m/s] at ``time_s`` [s], linear between its records."""
        return np.interp(np.asarray(time_s, dtype=float), self.sim.time_s, self.sim["v_mps"])
