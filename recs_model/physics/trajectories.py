"""The three deceleration trajectories: constant deceleration and the two optimal ones.

All three are written in one form, valid on 0 ≤ t ≤ t1 (V = 0 afterwards)::

    V(t) = cu e^{α (t − t1)} + cd e^{−α t} + β + s t

- trajectory 1, constant deceleration (eqs. 6–7): α = cu = cd = 0, β = V0, s = −V0²/(2X);
- trajectory 2, given X and t1 (eqs. 16–22): the Euler–Lagrange solution of
  2 a20 V'' − 2 a2 V = a1 + λ with the distance constraint ∫V dt = X;
- trajectory 3, given t1 only (eqs. 23–25): the same with λ = 0.

The exponential e^{α (t − t1)} is shifted so that nothing overflows for long braking.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .losses import PinCoefficients


@dataclass(frozen=True)
class Trajectory:
    """A reference velocity V(t) from V0 at t = 0 to standstill at t1.

    Attributes
    ----------
    number : int
        1, 2 or 3, the paper's trajectory number.
    v0_mps, t1_s : float
        Initial speed [m/s] and braking time [s].
    alpha_per_s : float
        α = √(a2/a20) [1/s] (0 for trajectory 1).
    c_up_mps, c_down_mps, beta_mps, slope_mps2 : float
        cu, cd, β [m/s] and s [m/s²] of the form above.
    multiplier : float
        The Lagrange multiplier λ [W s/m] of the distance constraint (0 for trajectories 1, 3).
    """

    number: int
    v0_mps: float
    t1_s: float
    beta_mps: float  # every trajectory has one (V0, the solved β, −a1/(2 a2)): no default
    alpha_per_s: float = 0.0
    c_up_mps: float = 0.0
    c_down_mps: float = 0.0
    slope_mps2: float = 0.0
    multiplier: float = 0.0

    def _exps(self, t):
        a = self.alpha_per_s
        return np.exp(a * (t - self.t1_s)), np.exp(-a * t)

    def while_braking(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """V(t) [m/s] and dV/dt [m/s²] at times ``t_s`` inside [0, t1] [s].

        :meth:`velocity` and :meth:`acceleration` are this, held at 0 after t1; called
        directly it costs a third of the two (the exponentials once, trajectory 1
        without them, no clipping): what the planning's checks and quadratures call, on
        every change of a setting.
        """
        if self.alpha_per_s == 0.0 and self.c_up_mps == 0.0 and self.c_down_mps == 0.0:
            # (0 + 0 + β) + s t is β + s t in floating point: the same bits
            return self.beta_mps + self.slope_mps2 * t_s, np.full_like(t_s, self.slope_mps2)
        up, down = self._exps(t_s)
        v = self.c_up_mps * up + self.c_down_mps * down + self.beta_mps + self.slope_mps2 * t_s
        a = self.alpha_per_s * (self.c_up_mps * up - self.c_down_mps * down) + self.slope_mps2
        return v, a

    def velocity(self, t_s):
        """Reference speed V(t) [m/s]; 0 after t1."""
        t = np.asarray(t_s, dtype=float)
        v, _ = self.while_braking(np.clip(t, 0.0, self.t1_s))
        return np.where(t > self.t1_s, 0.0, v)

    def acceleration(self, t_s):
        """Reference acceleration dV/dt [m/s²]; 0 after t1."""
        t = np.asarray(t_s, dtype=float)
        _, a = self.while_braking(np.clip(t, 0.0, self.t1_s))
        return np.where(t > self.t1_s, 0.0, a)

    def jerk(self, t_s):
        """Reference jerk d²V/dt² [m/s³]; 0 after t1."""
        t = np.asarray(t_s, dtype=float)
        tc = np.clip(t, 0.0, self.t1_s)
        up, down = self._exps(tc)
        j = self.alpha_per_s**2 * (self.c_up_mps * up + self.c_down_mps * down)
        return np.where(t > self.t1_s, 0.0, j)

    def position(self, t_s):
        """Distance travelled since t = 0 [m]; constant after t1."""
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.t1_s)
        x = self.beta_mps * t + 0.5 * self.slope_mps2 * t * t
        a = self.alpha_per_s
        if a > 0.0:
            x = x + (self.c_up_mps * (np.exp(a * (t - self.t1_s)) - math.exp(-a * self.t1_s))
                     + self.c_down_mps * (1.0 - np.exp(-a * t))) / a
        return x

    def distance(self) -> float:
        """Braking distance ∫₀^t1 V dt [m]."""
        return float(self.position(self.t1_s))

    def max_deceleration(self, n: int = 257) -> float:
        """Largest deceleration −dV/dt on [0, t1] [m/s²] (sampled, plus both ends)."""
        if self.alpha_per_s == 0.0:
            return max(0.0, -self.slope_mps2)  # constant: every sample is the slope
        _, acc = self.while_braking(_grid(self.t1_s, n))
        return float(max(0.0, -np.min(acc)))

    def as_array(self) -> np.ndarray:
        """The seven numbers (V0, t1, α, cu, cd, β, s) the simulation kernel reads."""
        return np.array([self.v0_mps, self.t1_s, self.alpha_per_s, self.c_up_mps,
                         self.c_down_mps, self.beta_mps, self.slope_mps2])


@functools.lru_cache(maxsize=8)
def _steps(n: int) -> np.ndarray:
    return np.arange(n, dtype=float)


def _grid(t1_s: float, n: int) -> np.ndarray:
    """``np.linspace(0, t1_s, n)``, the same bits, without its overhead."""
    t = _steps(n) * (t1_s / (n - 1))
    t[-1] = t1_s
    return t


class InfeasibleTrajectoryError(ValueError):
    """The requested trajectory does not exist or would reverse before the stop."""


def constant_deceleration(v0_mps: float, distance_m: float) -> Trajectory:
    """Trajectory 1: V = V0 − V0² t/(2X), t1 = 2X/V0 (eqs. 6–7)."""
    return Trajectory(number=1, v0_mps=v0_mps, t1_s=2.0 * distance_m / v0_mps,
                      beta_mps=v0_mps, slope_mps2=-v0_mps**2 / (2.0 * distance_m))


def _alpha(coeffs: PinCoefficients) -> float:
    if coeffs.a20 <= 0.0 or coeffs.a2 <= 0.0:
        raise InfeasibleTrajectoryError("the optimal trajectories need a20 > 0 and a2 > 0 "
                                   "(positive winding resistance and viscous resistance)")
    return math.sqrt(coeffs.a2 / coeffs.a20)


def optimal_fixed_distance(coeffs: PinCoefficients, v0_mps: float, distance_m: float,
                           t1_s: float) -> Trajectory:
    """Trajectory 2: minimum ∫Pin dt with V(0)=V0, V(t1)=0 and ∫V dt = X (eqs. 16–22)."""
    a = _alpha(coeffs)
    e = math.exp(-a * t1_s)
    integral = (1.0 - e) / a
    # unknowns cu, cd, β: V(0) = V0, V(t1) = 0, ∫V = X
    m = np.array([[e, 1.0, 1.0], [1.0, e, 1.0], [integral, integral, t1_s]])
    cu, cd, beta = np.linalg.solve(m, np.array([v0_mps, 0.0, distance_m]))
    multiplier = -2.0 * coeffs.a2 * beta - coeffs.a1
    return Trajectory(number=2, v0_mps=v0_mps, t1_s=t1_s, alpha_per_s=a, c_up_mps=float(cu),
                      c_down_mps=float(cd), beta_mps=float(beta), multiplier=float(multiplier))


def optimal_free_distance(coeffs: PinCoefficients, v0_mps: float, t1_s: float) -> Trajectory:
    """Trajectory 3: minimum ∫Pin dt with V(0)=V0, V(t1)=0, distance free (eqs. 23–25)."""
    a = _alpha(coeffs)
    beta = -coeffs.a1 / (2.0 * coeffs.a2)
    e = math.exp(-a * t1_s)
    cu, cd = np.linalg.solve(np.array([[e, 1.0], [1.0, e]]),
                             np.array([v0_mps - beta, -beta]))
    return Trajectory(number=3, v0_mps=v0_mps, t1_s=t1_s, alpha_per_s=a, c_up_mps=float(cu),
                      c_down_mps=float(cd), beta_mps=beta)


def reverses_before_stop(traj: Trajectory, n: int = 257) -> bool:
    """True if V(t) goes negative before t1, i.e. the car would have to back up.

    A trajectory that meets V(t1) = 0 from below has dV/dt > 0 at t1.
    """
    v, acc = traj.while_braking(_grid(traj.t1_s, n))
    v_scale = max(traj.v0_mps, 1e-9)
    return bool(np.min(v[:-1]) < -1e-9 * v_scale or acc[-1] > 1e-12 * v_scale)


def _free_beta(coeffs: PinCoefficients) -> float:
    return -coeffs.a1 / (2.0 * coeffs.a2)


def free_distance_m(coeffs: PinCoefficients, v0_mps: float, t1_s: float) -> float:
    """Distance of trajectory 3 braking in ``t1_s`` [m], in closed form.

    Integrating V = cu e^{α(t−t1)} + cd e^{−αt} + β with the two boundary conditions gives
    X(t1) = (V0 − 2β) tanh(α t1 / 2) / α + β t1.
    """
    a = _alpha(coeffs)
    beta = _free_beta(coeffs)
    return (v0_mps - 2.0 * beta) * math.tanh(0.5 * a * t1_s) / a + beta * t1_s


def longest_free_braking_time(coeffs: PinCoefficients, v0_mps: float) -> float:
    """Largest t1 for which trajectory 3 still ends at V = 0 without reversing [s].

    At this t1 the trajectory arrives at standstill with zero slope, cu = cd e^{−α t1};
    with the boundary conditions that is β e² + 2 (V0 − β) e + β = 0 for e = e^{−α t1},
    whose root in (0, 1) is taken. Infinite when β = 0 (no rolling resistance).
    """
    a = _alpha(coeffs)
    beta = _free_beta(coeffs)
    if beta >= 0.0:
        return math.inf
    e = ((v0_mps - beta) - math.sqrt(v0_mps * v0_mps - 2.0 * v0_mps * beta)) / (-beta)
    return -math.log(e) / a


def free_braking_time_for_distance(coeffs: PinCoefficients, v0_mps: float,
                                   distance_m: float) -> float:
    """The t1 for which trajectory 3 travels exactly ``distance_m`` (Table III) [s].

    X(t1) rises monotonically up to the longest feasible t1, so the root is unique.

    Raises
    ------
    InfeasibleTrajectoryError
        If X is longer than the longest distance trajectory 3 can cover before reversing.
    """
    t_max = longest_free_braking_time(coeffs, v0_mps)
    if math.isinf(t_max):
        x_max = v0_mps / _alpha(coeffs)
        t_hi = 1.0
        while free_distance_m(coeffs, v0_mps, t_hi) < distance_m and t_hi < 1e6:
            t_hi *= 2.0
    else:
        x_max = free_distance_m(coeffs, v0_mps, t_max)
        t_hi = t_max
    if distance_m >= x_max:
        raise InfeasibleTrajectoryError(
            f"no braking time t1 makes trajectory 3 reach X = {distance_m:.2f} m: at most "
            f"{x_max:.2f} m (t1 = {t_max:.2f} s) at this speed and k = {coeffs.k:.3f}")
    return brentq(lambda t1: free_distance_m(coeffs, v0_mps, t1) - distance_m, 0.0, t_hi,
                  xtol=1e-12, rtol=1e-13)
