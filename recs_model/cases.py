"""The six cases A–F of Table III: baseline k or kopt, times trajectories 1, 2 and 3.

:func:`plan_cases` turns parameters into the six (k, trajectory) pairs and checks that
each is feasible; it runs inside :class:`~recs_model.params.Parameters` validation, so a
``Parameters`` object always has a valid plan. :func:`compare_cases` simulates them and
returns a :class:`CaseTable`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _kernel as kern
from .losses import pin_coefficients
from .params import Parameters
from .simulation import SimResult, simulate_many, simulate_reference
from .trajectories import (
    InfeasibleTrajectoryError,
    Trajectory,
    constant_deceleration,
    free_braking_time_for_distance,
    optimal_fixed_distance,
    optimal_free_distance,
    reverses_before_stop,
)
from .units import GRAVITY_MPS2, j_to_kws, rpm_to_rad_s

CASE_NAMES = ("A", "B", "C", "D", "E", "F")

PAPER_T1_S = {"A": 6.57, "B": 6.57, "C": 7.87, "D": 6.57, "E": 6.57, "F": 10.0}
"""Table III: braking time of each case [s] (V0 = 30 km/h, X = 27.38 m)."""
PAPER_SIM_ENERGY_KWS = {"A": 18.99, "B": 19.01, "C": 19.96, "D": 21.18, "E": 21.20, "F": 22.08}
"""Table IV: simulated regenerative energy [kWs]."""
PAPER_EXP_ENERGY_KWS = {"A": (17.94, 0.14), "B": (17.96, 0.08), "C": (18.73, 0.14),
                        "D": (19.95, 0.24), "E": (19.97, 0.19), "F": (20.80, 0.25)}
"""Table V: experimental regenerative energy [kWs], mean and standard deviation of 7 runs."""

_GAUSS_T, _GAUSS_W = np.polynomial.legendre.leggauss(64)


@dataclass(frozen=True)
class PlannedCase:
    """One case before simulation: its name, distribution ratio and reference."""

    name: str
    k: float
    trajectory: Trajectory


def _field_error(field: str, message: str) -> ValueError:
    return ValueError(f"{field}: {message}")


def _tire_limit_mps2(params: Parameters, k: float) -> tuple[float, str]:
    """Deceleration at which the more loaded axle reaches the tire's peak force [m/s²]."""
    veh = params.vehicle
    peak = params.tire.d_peak * GRAVITY_MPS2
    front = peak * veh.lr_m / veh.wheelbase_m / max(1.0 - k, 1e-12)
    rear = peak * veh.lf_m / veh.wheelbase_m / max(k, 1e-12)
    return (front, "front") if front <= rear else (rear, "rear")


def plan_cases(params: Parameters) -> tuple[PlannedCase, ...]:
    """The six cases with their references, checked for feasibility.

    Raises
    ------
    ValueError
        Naming the scenario field to change: a trajectory that would reverse before the
        stop, an X that trajectory 3 cannot reach, or a deceleration beyond the tires.
    """
    sc = params.scenario
    v0 = sc.v0_mps
    x = sc.distance_m
    traj1 = constant_deceleration(v0, x)
    planned = []
    for names, k in ((("A", "B", "C"), sc.k_baseline), (("D", "E", "F"), params.k_opt)):
        coeffs = pin_coefficients(params, k)
        t1_2 = sc.t1_trajectory2_s if sc.t1_trajectory2_s is not None else traj1.t1_s
        traj2 = optimal_fixed_distance(coeffs, v0, x, t1_2)
        if reverses_before_stop(traj2):
            field = ("scenario.t1_trajectory2_s" if sc.t1_trajectory2_s is not None
                     else "scenario.distance_m")
            raise _field_error(field, f"with t1 = {t1_2:.2f} s and X = {x:.2f} m the optimal "
                               f"velocity of trajectory 2 (case {names[1]}) would go negative "
                               "before the stop; shorten t1 or lengthen X")
        if sc.t1_trajectory3_s is None:
            try:
                t1_3 = free_braking_time_for_distance(coeffs, v0, x)
            except InfeasibleTrajectoryError as err:
                raise _field_error("scenario.distance_m", f"case {names[2]}: {err}; "
                                   "shorten X or fix scenario.t1_trajectory3_s") from None
        else:
            t1_3 = sc.t1_trajectory3_s
        traj3 = optimal_free_distance(coeffs, v0, t1_3)
        if reverses_before_stop(traj3):
            raise _field_error("scenario.t1_trajectory3_s",
                               f"with t1 = {t1_3:.2f} s the optimal velocity of trajectory 3 "
                               f"(case {names[2]}) would go negative before the stop; "
                               "shorten t1")
        for name, traj in zip(names, (traj1, traj2, traj3), strict=True):
            limit, axle = _tire_limit_mps2(params, k)
            need = traj.max_deceleration()
            if need > limit:
                field = {1: "scenario.distance_m",
                         2: "scenario.t1_trajectory2_s" if sc.t1_trajectory2_s else
                         "scenario.distance_m",
                         3: "scenario.t1_trajectory3_s" if sc.t1_trajectory3_s else
                         "scenario.distance_m"}[traj.number]
                raise _field_error(field, f"case {name} needs a deceleration of {need:.2f} "
                                   f"m/s², more than the {axle} tires can transmit at "
                                   f"k = {k:.3f} (about {limit:.2f} m/s² with tire D = "
                                   f"{params.tire.d_peak:g}); lengthen X or lower V0")
            planned.append(PlannedCase(name=name, k=k, trajectory=traj))
    return tuple(planned)


def reference_energy_j(params: Parameters, k: float, traj: Trajectory) -> float:
    """Regenerated energy W = −∫₀^t1 Pin dt along the reference on the loss model [J].

    Slip is neglected here (eq. 14); Gauss–Legendre quadrature with 64 nodes is exact to
    rounding for trajectory 1 and far below 1e-9 relative for the exponentials.
    """
    coeffs = pin_coefficients(params, k)
    t = 0.5 * traj.t1_s * (_GAUSS_T + 1.0)
    pin = coeffs.power_w(traj.velocity(t), traj.acceleration(t))
    return float(-0.5 * traj.t1_s * np.dot(_GAUSS_W, pin))


@dataclass(frozen=True)
class CaseResult:
    """One case, simulated.

    Attributes
    ----------
    name, k, trajectory : str, float, Trajectory
    energy_j : float
        Regenerated energy along the reference on the loss model [J].
    sim : SimResult
        The closed-loop run.
    gain_percent : float
        Simulated energy over case A's, in percent.
    warnings : tuple of str
        Motor ratings (Table II) exceeded during the run.
    """

    name: str
    k: float
    trajectory: Trajectory
    energy_j: float
    sim: SimResult
    gain_percent: float
    warnings: tuple[str, ...] = ()

    @property
    def t1_s(self) -> float:
        """Braking time [s]."""
        return self.trajectory.t1_s

    @property
    def distance_m(self) -> float:
        """Distance of the reference trajectory [m]."""
        return self.trajectory.distance()

    def to_dict(self) -> dict:
        """The case as a JSON-ready dict (energies in kWs, the paper's unit)."""
        return {
            "case": self.name,
            "k": self.k,
            "trajectory": self.trajectory.number,
            "t1_s": self.t1_s,
            "distance_m": self.distance_m,
            "energy_kws": j_to_kws(self.energy_j),
            "sim_energy_kws": j_to_kws(self.sim.energy_j),
            "sim_distance_m": self.sim.distance_m,
            "gain_percent": self.gain_percent,
            "copper_loss_kws": j_to_kws(self.sim.copper_loss_j),
            "slip_loss_kws": j_to_kws(self.sim.slip_loss_j),
            "resistance_loss_kws": j_to_kws(self.sim.resistance_loss_j),
            "max_deceleration_mps2": self.trajectory.max_deceleration(),
            "paper_t1_s": PAPER_T1_S[self.name],
            "paper_sim_energy_kws": PAPER_SIM_ENERGY_KWS[self.name],
            "warnings": list(self.warnings),
        }


@dataclass(frozen=True)
class CaseTable:
    """The A–F comparison (Tables III–IV) for one parameter set."""

    params: Parameters
    k_opt: float
    cases: tuple[CaseResult, ...]

    def __getitem__(self, name: str) -> CaseResult:
        for case in self.cases:
            if case.name == name:
                return case
        raise KeyError(name)

    def to_dict(self) -> dict:
        """``{"k_opt": …, "cases": [{"case": "A", …}, …]}``, the CLI's JSON output."""
        return {"k_opt": self.k_opt, "cases": [c.to_dict() for c in self.cases]}

    def plot(self, which: str = "dashboard"):
        """A plotly figure of the comparison (see :mod:`recs_model.figures`)."""
        from . import figures

        return figures.FIGURES[which](self)


def _motor_warnings(params: Parameters, sim: SimResult) -> tuple[str, ...]:
    peaks = np.max(np.abs(sim.outputs[:, [kern.A_T_F, kern.A_T_R, kern.A_P_F, kern.A_P_R]]),
                   axis=0)
    omega = np.max(np.abs(sim.states[:, 1:3]), axis=0)
    found = []
    for i, (axle, motor) in enumerate((("front", params.motors.front),
                                       ("rear", params.motors.rear))):
        t_peak, p_peak, w_peak = peaks[i], peaks[2 + i] / 2.0, omega[i]  # power per motor
        if t_peak > motor.max_torque_nm:
            found.append(f"{axle} motor torque {t_peak:.0f} N m exceeds its maximum "
                         f"{motor.max_torque_nm:.0f} N m")
        if p_peak > motor.max_power_w:
            found.append(f"{axle} motor power {p_peak / 1e3:.1f} kW exceeds its maximum "
                         f"{motor.max_power_w / 1e3:.1f} kW")
        if w_peak > rpm_to_rad_s(motor.max_speed_rpm):
            found.append(f"{axle} wheel speed {w_peak * 60 / (2 * np.pi):.0f} rpm exceeds the "
                         f"motor's maximum {motor.max_speed_rpm:.0f} rpm")
    return tuple(found)


def compare_cases(params: Parameters | None = None, reference: bool = False) -> CaseTable:
    """Simulate cases A–F and tabulate their energies (Tables III–IV).

    Parameters
    ----------
    params : Parameters, optional
        Defaults to the paper's set-up, ``Parameters()``.
    reference : bool
        Simulate with the slow Radau oracle instead of the compiled path (for checks).

    Returns
    -------
    CaseTable

    Examples
    --------
    >>> from recs_model import Parameters, compare_cases
    >>> table = compare_cases(Parameters())
    >>> [c["case"] for c in table.to_dict()["cases"]]
    ['A', 'B', 'C', 'D', 'E', 'F']
    """
    params = Parameters() if params is None else params
    planned = params._plan if params._plan is not None else plan_cases(params)
    runs = [(params, pc.trajectory, pc.k) for pc in planned]
    sims = [simulate_reference(*run) for run in runs] if reference else simulate_many(runs)
    base = sims[0].energy_j
    cases = tuple(
        CaseResult(name=pc.name, k=pc.k, trajectory=pc.trajectory,
                   energy_j=reference_energy_j(params, pc.k, pc.trajectory), sim=sim,
                   gain_percent=100.0 * (sim.energy_j / base - 1.0) if base != 0 else 0.0,
                   warnings=_motor_warnings(params, sim))
        for pc, sim in zip(planned, sims, strict=True))
    return CaseTable(params=params, k_opt=params.k_opt, cases=cases)
