"""Closed-loop braking simulation of Fig. 6, with wheel dynamics and Magic Formula tires.

The speed controller is feedforward (M a*, plus FDR(V*)) and a PI on the speed error,
its gains placing both closed-loop poles of V/Fall = 1/(M s) at −p (eq. 27). The force
command is split front/rear by k (eqs. 4–5) and turned into a torque reference with the
nominal slip (eq. 26), which the motors are assumed to track exactly. Each axle's two
wheels follow Jω ω' = T − r F(s) (eq. 1) with static axle loads; the body follows
M V' = 2 (Ff + Fr) − FDR(V) (eqs. 2–3, 13).

Two integrators of the same equations are provided: :func:`simulate`, the compiled
fixed-step ROS2 path used everywhere, and :func:`simulate_reference`, scipy's Radau at
tight tolerance, the accuracy oracle.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .. import catalogue
from ..params import Parameters
from ..physics.trajectories import Trajectory
from ..units import GRAVITY_MPS2
from . import _kernel as kern
from . import record_buffers


def parameter_vector(params: Parameters, k: float) -> np.ndarray:
    """Pack the parameters and distribution ratio ``k`` in the kernel's layout."""
    veh = params.vehicle
    g_load = veh.mass_kg * GRAVITY_MPS2
    kp, ki = params.controller.pi_gains(veh.mass_kg)
    tire = params.tire
    p = np.empty(kern.N_PARAMS)
    p[kern.P_M] = veh.mass_kg
    p[kern.P_R] = veh.wheel_radius_m
    p[kern.P_JF] = veh.wheel_inertia_front_kgm2
    p[kern.P_JR] = veh.wheel_inertia_rear_kgm2
    p[kern.P_NF] = 0.5 * g_load * veh.lr_m / veh.wheelbase_m
    p[kern.P_NR] = 0.5 * g_load * veh.lf_m / veh.wheelbase_m
    p[kern.P_CF] = params.motors.front.loss_coefficient
    p[kern.P_CR] = params.motors.rear.loss_coefficient
    p[kern.P_F0] = params.resistance.rolling_coefficient * g_load
    p[kern.P_B] = params.resistance.viscous_n_s_per_m
    p[kern.P_MFB] = tire.b_stiffness
    p[kern.P_MFC] = tire.c_shape
    p[kern.P_MFD] = tire.d_peak
    p[kern.P_MFE] = tire.e_curvature
    p[kern.P_KP] = kp
    p[kern.P_KI] = ki
    p[kern.P_SLIP] = params.controller.nominal_slip
    p[kern.P_FF] = 1.0 if params.controller.resistance_feedforward else 0.0
    p[kern.P_K] = k
    p[kern.P_VFLOOR] = params.simulation.slip_speed_floor_mps
    p[kern.P_VSMOOTH] = params.simulation.rolling_smoothing_mps
    p[kern.P_DN] = (veh.mass_kg * veh.cg_height_m / (2.0 * veh.wheelbase_m)
                    if veh.load_transfer else 0.0)
    p[kern.P_ETA] = params.controller.grip_utilisation
    p[kern.P_TAUB] = params.controller.brake_time_constant_s
    front, rear = params.motors.front, params.motors.rear
    p[kern.P_TMAXF], p[kern.P_TMAXR] = front.max_torque_nm, rear.max_torque_nm
    p[kern.P_PMAXF], p[kern.P_PMAXR] = front.max_power_w, rear.max_power_w
    p[kern.P_KTF] = front.torque_constant_nm_per_a
    p[kern.P_KTR] = rear.torque_constant_nm_per_a
    loss = params.losses
    p[kern.P_INVV] = (loss.inverter_drop_v + loss.switching_coefficient * loss.dc_link_v
                      if loss.inverter else 0.0)
    p[kern.P_INVR] = loss.inverter_resistance_ohm if loss.inverter else 0.0
    p[kern.P_FEH] = loss.iron_hysteresis_w_s if loss.iron else 0.0
    p[kern.P_FEE] = loss.iron_eddy_w_s2 if loss.iron else 0.0
    p[kern.P_DRAG] = loss.drag_torque_nm if loss.mechanical else 0.0
    return p


def initial_state(params: Parameters, traj: Trajectory) -> np.ndarray:
    """Cruising at V0 with freely rolling wheels, controller integrator at zero."""
    y0 = np.zeros(kern.N_STATES)
    y0[kern.S_V] = traj.v0_mps
    y0[kern.S_WF] = y0[kern.S_WR] = traj.v0_mps / params.vehicle.wheel_radius_m
    return y0


def step_counts(params: Parameters, traj: Trajectory) -> tuple[int, int]:
    """Steps on [0, t1] (at most ``dt_s``) and after it (at most ``hold_dt_s``).

    The braking gets at least ``min_braking_steps`` steps, so that a short stop from a
    low speed is resolved as finely as the paper's.
    """
    dt = params.simulation.dt_s
    n1 = max(params.simulation.min_braking_steps, math.ceil(traj.t1_s / dt - 1e-9))
    n2 = math.ceil(params.simulation.hold_s / params.simulation.hold_dt_s - 1e-9)
    return n1, n2


@dataclass(frozen=True)
class SimResult:
    """Time series of one closed-loop run (SI units; forces and torques per wheel).

    Signals are read by name, ``sim["v_mps"]``; :attr:`signals` lists them and
    :data:`recs_model.catalogue.SIGNALS` describes each (unit, label, source). An
    unknown name raises a KeyError that lists the known ones.

    Attributes
    ----------
    k : float
        Distribution ratio used.
    trajectory : Trajectory or None
        The reference followed (None for a tabulated one,
        :mod:`recs_model.cycle_loop`: the signal ``v_ref_mps`` has it).
    time_s : ndarray
        Sample times [s] (every integrator step, or every ``stride``-th).
    states : ndarray, shape (n, N_STATES)
        The kernel's state vector (``_kernel.STATE_NAMES``) at each sample.
    outputs : ndarray, shape (n, N_ALG)
        The kernel's algebraic outputs (``_kernel.OUTPUT_NAMES``) at each sample.
    refinements : int
        Times the run was integrated again with finer steps because its energy balance
        did not close (0 in the paper's range; see :data:`BALANCE_RTOL`).
    balance_residual : float
        Energy-balance residual of the run, relative to the energy that flows.
    stride : int
        Integrator steps per recorded sample (1: every step, the split first steps too;
        the final sample is always recorded, and the energies are the run's whatever the
        stride).
    """

    k: float
    trajectory: Trajectory | None
    time_s: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    wheel_inertia_kgm2: tuple[float, float] = field(default=(0.0, 0.0))
    mass_kg: float = 0.0
    refinements: int = 0
    balance_residual: float = math.nan
    stride: int = 1

    @property
    def steps(self) -> int:
        """Recorded samples less the final one (the integrator steps taken, with
        ``stride`` 1)."""
        return len(self.time_s) - 1

    @property
    def signals(self) -> tuple[str, ...]:
        """Names of every recorded signal, in catalogue (CSV) order."""
        return catalogue.signal_names()

    def __getitem__(self, name: str) -> np.ndarray:
        sig = catalogue.signal(name)
        if sig.state is not None:
            return self.states[:, kern.STATE_NAMES.index(sig.state)]
        if sig.output is not None:
            return self.outputs[:, kern.OUTPUT_NAMES.index(sig.output)]
        if sig.derive is not None:
            return np.asarray(sig.derive(self.__getitem__))
        return self.time_s

    def final(self, name: str) -> float:
        """The last sample of signal ``name`` (cumulative energies: the run's total)."""
        return float(self[name][-1])

    def to_pandas(self):
        """Every signal as a pandas DataFrame indexed by ``time_s`` (needs pandas)."""
        import pandas as pd

        return pd.DataFrame({name: self[name] for name in self.signals}).set_index("time_s")

    @property
    def energy_j(self) -> float:
        """Regenerated energy W over the whole run [J] (eq. 15)."""
        return self.final("energy_j")

    @property
    def distance_m(self) -> float:
        """Distance travelled until the end of the run [m]."""
        return self.final("position_m")

    @property
    def copper_loss_j(self) -> float:
        """Copper loss of the four motors [J]."""
        return self.final("copper_loss_j")

    @property
    def slip_loss_j(self) -> float:
        """Energy dissipated in tire slip [J]."""
        return self.final("slip_loss_j")

    @property
    def resistance_loss_j(self) -> float:
        """Energy dissipated by the driving resistance [J]."""
        return self.final("resistance_loss_j")

    @property
    def friction_loss_j(self) -> float:
        """Energy dissipated in the friction brakes, both axles [J]."""
        return self.final("friction_loss_j")

    @property
    def other_losses_j(self) -> float:
        """Inverter, iron and mechanical losses (zero unless switched on) [J]."""
        return (self.final("inverter_loss_j") + self.final("iron_loss_j")
                + self.final("mechanical_loss_j"))

    def kinetic_energy_j(self) -> np.ndarray:
        """Kinetic energy of body and four wheels at each sample [J]."""
        jf, jr = self.wheel_inertia_kgm2
        return (0.5 * self.mass_kg * self["v_mps"]**2
                + jf * self["omega_front_rad_s"]**2 + jr * self["omega_rear_rad_s"]**2)


def _result(params, traj, k, t, y, alg, refinements=0, residual=math.nan,
            stride=1) -> SimResult:
    veh = params.vehicle
    return SimResult(k=k, trajectory=traj, time_s=t, states=y, outputs=alg,
                     wheel_inertia_kgm2=(veh.wheel_inertia_front_kgm2,
                                         veh.wheel_inertia_rear_kgm2),
                     mass_kg=veh.mass_kg, refinements=refinements,
                     balance_residual=residual, stride=stride)


def simulate(params: Parameters, traj: Trajectory, k: float) -> SimResult:
    """Simulate the closed loop following ``traj`` with distribution ratio ``k``.

    Parameters
    ----------
    params : Parameters
    traj : Trajectory
        Reference velocity; the run lasts t1 + ``params.simulation.hold_s``.
    k : float
        Front–rear distribution ratio in [0, 1].

    Returns
    -------
    SimResult
        Every step of the run.
    """
    return simulate_many([(params, traj, k)])[0]


class _Packed(NamedTuple):
    """Runs in the kernel's layout (the arguments of ``_kernel.integrate_batch``).

    ``ref_t``, ``ref_v``, ``ref_n`` are flat over all tabulated runs (sample times [s],
    speeds [m/s], steps of the interval starting at the sample); run i's samples start
    at ``ref_start[i]``, ``ref_count[i]`` of them (0: the analytic trajectory ``tr[i]``).
    """

    p: np.ndarray
    tr: np.ndarray
    y0: np.ndarray
    n1: np.ndarray
    n2: np.ndarray
    hold: np.ndarray
    ref_t: np.ndarray
    ref_v: np.ndarray
    ref_n: np.ndarray
    ref_start: np.ndarray
    ref_count: np.ndarray
    stride: np.ndarray

    def rows(self) -> np.ndarray:
        """Recorded samples of each run."""
        out = np.empty(len(self.p), dtype=np.int64)
        for i, (n1, n2, count, stride) in enumerate(zip(self.n1, self.n2, self.ref_count,
                                                        self.stride, strict=True)):
            if count == 0:
                out[i] = kern.rows_needed(n1, n2, int(stride))
            else:
                a = self.ref_start[i]
                out[i] = kern.rows_needed_tabulated(self.ref_n[a:a + count - 1], n2,
                                                    int(stride))
        return out


def _pack(runs):
    n_runs = len(runs)
    p = np.empty((n_runs, kern.N_PARAMS))
    tr = np.empty((n_runs, len(kern.TRAJECTORY_NAMES)))
    y0 = np.empty((n_runs, kern.N_STATES))
    n1 = np.empty(n_runs, dtype=np.int64)
    n2 = np.empty(n_runs, dtype=np.int64)
    hold = np.empty(n_runs)
    for i, (params, traj, k) in enumerate(runs):
        p[i] = parameter_vector(params, k)
        tr[i] = traj.as_array()
        y0[i] = initial_state(params, traj)
        n1[i], n2[i] = step_counts(params, traj)
        hold[i] = params.simulation.hold_s
    zeros = np.zeros(n_runs, dtype=np.int64)
    return _Packed(p, tr, y0, n1, n2, hold, np.empty(0), np.empty(0),
                   np.empty(0, dtype=np.int64), zeros, zeros.copy(), np.ones(n_runs, np.int64))


_N_THREADS = max(1, min(os.cpu_count() or 1, 8))
_POOL = ThreadPoolExecutor(max_workers=_N_THREADS, thread_name_prefix="recs-sim")

BACKGROUND_NICENESS = 19
"""Nice value of the threads of background batch runs (what is left of their priority
where the idle policy is refused)."""


def lower_thread_priority(niceness: int = BACKGROUND_NICENESS) -> bool:
    """Let the calling thread run only on CPU time that normal threads leave.

    On Linux, where policy and nice value are per thread, the thread gets the nice value
    ``niceness`` (never a higher priority than it has) and the ``SCHED_IDLE`` policy:
    a normal thread that wakes up preempts it at once. (With a nice value alone a woken
    thread may wait for the end of the running one's slice; on two cores, twelve live
    recomputes beside two sweeps then still had up to three times the p95 of those
    beside none.) Elsewhere nothing changes. There is no way back without privileges:
    call it on a thread of its own, and only on one that spends its time outside the GIL
    (a thread starved while holding it would stall every other).

    Returns
    -------
    bool
        True when the thread now runs at the idle policy or at ``niceness``.
    """
    if not sys.platform.startswith("linux"):
        return False
    tid = threading.get_native_id()
    lowered = False
    try:
        if os.getpriority(os.PRIO_PROCESS, tid) < niceness:
            os.setpriority(os.PRIO_PROCESS, tid, niceness)
        lowered = True
    except OSError:
        pass
    try:
        os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
        lowered = True
    except (OSError, AttributeError):
        pass
    return lowered


# Threads for batch runs that must not hold up the interactive ones (a dashboard's
# sweeps): their own queue, so a live recompute never waits behind a sweep's chunk, and
# the idle policy, so that it does not share the cores with one either. They run the
# kernel, which drops the GIL, and little else.
_BACKGROUND_POOL = ThreadPoolExecutor(max_workers=_N_THREADS,
                                      thread_name_prefix="recs-sim-background",
                                      initializer=lower_thread_priority)
_local = threading.local()


@contextlib.contextmanager
def background():
    """Inside, the batch runs of the calling thread go to low-priority threads.

    For work that many people wait on less than on their sliders: the dashboard runs its
    sweeps and studies in here, the live recomputes outside. Results are the same.

    Examples
    --------
    >>> from recs_model.sweep import run_sweep
    >>> with background():
    ...     result = run_sweep(["scenario.v0_kmh=20:40:3"])
    """
    before = getattr(_local, "background", False)
    _local.background = True
    try:
        yield
    finally:
        _local.background = before


def _pool() -> ThreadPoolExecutor:
    return _BACKGROUND_POOL if getattr(_local, "background", False) else _POOL


def _buffers(total: int, workspace: dict | None):
    """Flat record buffers for ``total`` samples; taken from ``workspace`` (grown there
    when too small) so that a caller running many batches touches fresh memory once,
    else views of one buffer that :mod:`~recs_model.record_buffers` lends again once its
    results are gone."""
    if workspace is None:
        buf = record_buffers.take(total * (1 + kern.N_STATES + kern.N_ALG))
        y_end = total * (1 + kern.N_STATES)
        return buf[:total], buf[total:y_end], buf[y_end:]
    if workspace.get("rows", -1) < total:
        workspace.update(rows=total, t=np.empty(total), y=np.empty(total * kern.N_STATES),
                         alg=np.empty(total * kern.N_ALG))
    return (workspace["t"][:total], workspace["y"][:total * kern.N_STATES],
            workspace["alg"][:total * kern.N_ALG])


def _run(packed: _Packed, record: bool, workspace: dict | None = None):
    """Run packed runs, shared out over the pool's threads (the kernel drops the GIL).

    With ``workspace`` (a dict, kept by the caller between calls) the record buffers are
    reused: the series returned are then views that the next call overwrites.
    """
    pk = packed
    n_runs = len(pk.p)
    rows = pk.rows()
    offsets = np.concatenate([[0], np.cumsum(rows)]).astype(np.int64)
    total = int(offsets[-1]) if record else 0
    t, y, alg = _buffers(total, workspace)
    final = np.empty((n_runs, kern.N_STATES))
    # balance the chunks by step count, not by run count
    pool = _pool()
    n_chunks = min(n_runs, pool._max_workers)
    bounds = np.searchsorted(np.cumsum(rows), np.linspace(0, rows.sum(), n_chunks + 1)[1:-1])
    edges = [0, *sorted({int(b) + 1 for b in bounds if 0 <= b < n_runs - 1}), n_runs]

    def chunk(a, b):
        kern.integrate_batch(pk.p[a:b], pk.tr[a:b], pk.y0[a:b], pk.n1[a:b], pk.n2[a:b],
                             pk.hold[a:b], offsets[a:b], t, y, alg, record, final[a:b],
                             pk.ref_t, pk.ref_v, pk.ref_n, pk.ref_start[a:b],
                             pk.ref_count[a:b], pk.stride[a:b])

    pieces = list(itertools.pairwise(edges))
    if len(pieces) == 1:
        chunk(0, n_runs)
    elif pool is _POOL:
        # the calling thread takes the first chunk itself: waking a pool thread costs
        # ~0.1 ms here, a tenth of a live recompute
        futures = [pool.submit(chunk, a, b) for a, b in pieces[1:]]
        chunk(*pieces[0])
        for future in futures:
            future.result()
    else:  # background: every chunk at the pool's low priority, none on the caller's
        for future in [pool.submit(chunk, a, b) for a, b in pieces]:
            future.result()
    return offsets, t, y.reshape(total, kern.N_STATES), alg.reshape(total, kern.N_ALG), final


BALANCE_RTOL = 1e-3
"""Largest energy-balance residual of a run, relative to the energy that flows,
before the run is integrated again with finer steps (see :func:`_run_checked`)."""
REFINE_FACTOR = 4
MAX_REFINEMENTS = 2


def balance_residual(p: np.ndarray, y0: np.ndarray, final: np.ndarray) -> np.ndarray:
    """Energy-balance residual of runs, relative to the energy that flows [–].

    (KE0 − KE_end) − (W + every loss of ``_kernel.LOSS_STATES``): zero for the exact solution
    of the model, so it measures the integration error of each run (a posteriori). The
    scale is the larger of KE0 and |W| + losses (the motors can pump in more than KE0).
    """
    def kinetic(y):
        return (0.5 * p[:, kern.P_M] * y[:, kern.S_V] ** 2
                + p[:, kern.P_JF] * y[:, kern.S_WF] ** 2 + p[:, kern.P_JR] * y[:, kern.S_WR] ** 2)

    ke0 = kinetic(y0)
    losses = final[:, list(kern.LOSS_STATES)].sum(axis=1)
    budget = final[:, kern.S_EREG] + losses
    flow = np.abs(final[:, kern.S_EREG]) + losses
    return (ke0 - kinetic(final) - budget) / np.maximum(np.maximum(ke0, flow), 1e-12)


def _subset(packed: _Packed, idx, factor: int) -> _Packed:
    """Runs ``idx`` of ``packed`` with ``factor`` times more steps (and a record stride
    ``factor`` times larger, so that they record the same times)."""
    pk = packed
    stride = pk.stride[idx]
    return pk._replace(p=pk.p[idx], tr=pk.tr[idx], y0=pk.y0[idx], n1=pk.n1[idx] * factor,
                       n2=pk.n2[idx] * factor, hold=pk.hold[idx], ref_n=pk.ref_n * factor,
                       ref_start=pk.ref_start[idx], ref_count=pk.ref_count[idx],
                       stride=np.where(stride > 1, stride * factor, 1))


def _run_checked(packed, record: bool, workspace: dict | None = None):
    """:func:`_run`, then every run whose energy balance does not close to
    :data:`BALANCE_RTOL` again with :data:`REFINE_FACTOR` times more steps (twice at most).

    The fixed steps suit the paper's range; at extreme settings (a light car on heavy
    wheels whose slip still chatters at standstill) they do not, and the balance shows it.
    ``workspace``: see :func:`_run` (the first pass only; refined runs get fresh buffers).

    Returns
    -------
    final : ndarray (n_runs, N_STATES)
    series : list of (t, y, alg) per run (empty lists unless ``record``)
    refinements, residual : ndarray (n_runs,)
        Refinement rounds taken, and the balance residual of the run kept.
    """
    offsets, t, y, alg, final = _run(packed, record, workspace)
    n_runs = len(final)
    series = ([(t[a:b], y[a:b], alg[a:b]) for a, b in itertools.pairwise(offsets)]
              if record else [])
    refinements = np.zeros(n_runs, dtype=np.int64)
    residual = balance_residual(packed.p, packed.y0, final)
    for round_ in range(1, MAX_REFINEMENTS + 1):
        bad = np.flatnonzero(np.abs(residual) > BALANCE_RTOL)
        if bad.size == 0:
            break
        sub = _subset(packed, bad, REFINE_FACTOR ** round_)
        offsets, t, y, alg, sub_final = _run(sub, record)
        sub_residual = balance_residual(sub.p, sub.y0, sub_final)
        for j, i in enumerate(bad):
            final[i], residual[i], refinements[i] = sub_final[j], sub_residual[j], round_
            if record:
                a, b = offsets[j], offsets[j + 1]
                series[i] = (t[a:b], y[a:b], alg[a:b])
    return final, series, refinements, residual


def simulate_many(runs: list[tuple[Parameters, Trajectory, float]]) -> list[SimResult]:
    """Simulate several runs ``(params, trajectory, k)`` in parallel, fully recorded."""
    _, series, refinements, residual = _run_checked(_pack(runs), record=True)
    return [_result(params, traj, k, t, y, alg, int(ref), float(res))
            for (params, traj, k), (t, y, alg), ref, res
            in zip(runs, series, refinements, residual, strict=True)]


def simulate_final_states(runs: list[tuple[Parameters, Trajectory, float]]) -> np.ndarray:
    """Final states (n_runs, N_STATES) of many runs at once, computed in parallel.

    Each run is ``(params, trajectory, k)``; column ``_kernel.S_EREG`` is the
    regenerated energy [J] and ``_kernel.S_X`` the distance [m]. Nothing but the end
    state is kept, which makes this the entry point for parameter sweeps.
    """
    return _run_checked(_pack(runs), record=False)[0]


def simulate_reference(params: Parameters, traj: Trajectory, k: float, rtol: float = 1e-9,
                       atol: float = 1e-9, samples_per_s: int = 100) -> SimResult:
    """The same closed loop with scipy's Radau at tight tolerance (accuracy oracle).

    The two segments [0, t1] and [t1, t1 + hold] are integrated separately so that the
    jump of the reference acceleration at t1 falls on an integration boundary.
    """
    from scipy.integrate import solve_ivp

    p = parameter_vector(params, k)
    tr = traj.as_array()
    dy = np.empty(kern.N_STATES)
    alg = np.empty(kern.N_ALG)
    jac = np.empty((kern.N_STIFF, kern.N_STIFF))
    dfdt = np.empty(kern.N_STIFF)
    y = initial_state(params, traj)
    times, states, outputs = [], [], []
    bounds = [(0.0, traj.t1_s), (traj.t1_s, traj.t1_s + params.simulation.hold_s)]
    for segment, (ta, tb) in enumerate(bounds):
        if tb <= ta:
            continue

        def rhs(t, yy, segment=segment):
            kern.evaluate(t, yy, p, tr, segment, dy, alg, jac, dfdt)
            return dy.copy()

        n_eval = max(2, int((tb - ta) * samples_per_s) + 1)
        sol = solve_ivp(rhs, (ta, tb), y, method="Radau", rtol=rtol, atol=atol,
                        t_eval=np.linspace(ta, tb, n_eval))
        if not sol.success:
            raise RuntimeError(f"reference integration failed: {sol.message}")
        for ti, yi in zip(sol.t, sol.y.T, strict=True):
            kern.evaluate(ti, yi, p, tr, segment, dy, alg, jac, dfdt)
            times.append(ti)
            states.append(yi.copy())
            outputs.append(alg.copy())
        y = sol.y[:, -1].copy()
    return _result(params, traj, k, np.array(times), np.array(states), np.array(outputs))
