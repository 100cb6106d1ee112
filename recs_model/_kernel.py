"""Compiled right-hand side and fixed-step integrator of the closed loop (Fig. 6).

Everything here works on flat float arrays so that numba can compile it once and cache
the machine code on disk (``cache=True``; set ``NUMBA_CACHE_DIR`` where the package folder
is read-only). :mod:`recs_model.simulation` builds the arrays from
:class:`~recs_model.params.Parameters` and wraps the results.

State vector ``y`` (SI):

    0 V      vehicle speed                    5 E_reg   regenerated energy −∫Pin dt
    1 ωf     front wheel speed                6 E_cu    copper loss ∫Pc dt
    2 ωr     rear wheel speed                 7 E_slip  tire slip loss ∫Σ F (rω − V) dt
    3 z      integral of the speed error      8 E_res   driving-resistance loss ∫FDR V dt
    4 x      position

The stiff part is (V, ωf, ωr, z): at low speed the slip ratio makes the wheel modes fast
(thousands of 1/s). The integrator is ROS2 (Verwer et al. 1999), a two-stage, L-stable,
linearly implicit Rosenbrock–W method whose order 2 does not depend on the Jacobian used,
so the exact 4×4 Jacobian of the stiff part is enough and the energy and position
quadratures ride along explicitly. The explicit time dependence (the reference) enters
through ∂f/∂t, which cut the error about a hundredfold against leaving it out.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Layouts of the flat arrays, by name. The index constants are unpacked from the name
# tuples, so a slot added to one without the other fails at import, not in a result.
PARAM_NAMES = ("mass", "radius", "inertia_front", "inertia_rear", "load_front", "load_rear",
               "c_front", "c_rear", "rolling_force", "viscous", "mf_b", "mf_c", "mf_d",
               "mf_e", "kp", "ki", "nominal_slip", "resistance_ff", "k", "slip_floor",
               "rolling_smoothing")
(P_M, P_R, P_JF, P_JR, P_NF, P_NR, P_CF, P_CR, P_F0, P_B, P_MFB, P_MFC, P_MFD, P_MFE, P_KP,
 P_KI, P_SLIP, P_FF, P_K, P_VFLOOR, P_VSMOOTH) = range(len(PARAM_NAMES))
N_PARAMS = len(PARAM_NAMES)
# trajectory vector layout (see Trajectory.as_array)
TRAJECTORY_NAMES = ("v0", "t1", "alpha", "c_up", "c_down", "beta", "slope")
T_V0, T_T1, T_ALPHA, T_CU, T_CD, T_BETA, T_SLOPE = range(len(TRAJECTORY_NAMES))
STATE_NAMES = ("v", "omega_front", "omega_rear", "speed_error_integral", "position",
               "energy_regenerated", "copper_loss", "slip_loss", "resistance_loss")
(S_V, S_WF, S_WR, S_Z, S_X, S_EREG, S_ECU, S_ESLIP, S_ERES) = range(len(STATE_NAMES))
N_STATES = len(STATE_NAMES)
N_STIFF = 4  # V, ωf, ωr, z: the first four states
# algebraic outputs
OUTPUT_NAMES = ("v_ref", "a_ref", "slip_front", "slip_rear", "force_front", "force_rear",
                "torque_front", "torque_rear", "power_front", "power_rear")
(A_VREF, A_AREF, A_SLIP_F, A_SLIP_R, A_FX_F, A_FX_R, A_T_F, A_T_R, A_P_F,
 A_P_R) = range(len(OUTPUT_NAMES))
N_ALG = len(OUTPUT_NAMES)

GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


@njit(cache=True)
def reference(t, tr, segment):
    """Reference speed, acceleration and jerk; segment 0 is braking [0, t1], 1 standstill."""
    if segment == 1:
        return 0.0, 0.0, 0.0
    a = tr[T_ALPHA]
    up = math.exp(a * (t - tr[T_T1]))
    down = math.exp(-a * t)
    v = tr[T_CU] * up + tr[T_CD] * down + tr[T_BETA] + tr[T_SLOPE] * t
    acc = a * (tr[T_CU] * up - tr[T_CD] * down) + tr[T_SLOPE]
    jerk = a * a * (tr[T_CU] * up + tr[T_CD] * down)
    return v, acc, jerk


@njit(cache=True)
def _tanh(x):
    # tanh is exactly ±1 in double precision beyond |x| ≈ 19.1; skip the call there
    if x > 20.0:
        return 1.0
    if x < -20.0:
        return -1.0
    return math.tanh(x)


@njit(cache=True)
def magic_formula(s, b, c, d, e):
    """Normalised tire force F/N and its slope d(F/N)/ds at slip ratio ``s``."""
    bs = b * s
    phi = bs - e * (bs - math.atan(bs))
    dphi = b - e * (b - b / (1.0 + bs * bs))
    ang = c * math.atan(phi)
    return d * math.sin(ang), d * math.cos(ang) * c / (1.0 + phi * phi) * dphi


@njit(cache=True)
def _slip(v, w, r, vfloor):
    """Slip ratio (rω − V)/max(|V|, |rω|, v_floor) and its partials wrt V and ω."""
    rw = r * w
    av = abs(v)
    arw = abs(rw)
    den = max(av, arw, vfloor)
    s = (rw - v) / den
    ds_dv = -1.0 / den
    ds_dw = r / den
    if den == av and av > vfloor:
        ds_dv -= s / den * (1.0 if v >= 0.0 else -1.0)
    elif den == arw and arw > vfloor:
        ds_dw -= s / den * r * (1.0 if w >= 0.0 else -1.0)
    return s, ds_dv, ds_dw


@njit(cache=True)
def evaluate(t, y, p, tr, segment, dy, alg, jac, dfdt):
    """Time derivative ``dy`` of the state, the algebraic outputs ``alg``, the Jacobian
    ``jac`` (4×4) and the time derivative ``dfdt`` (4) of the stiff part.

    The Jacobian costs no transcendental function beyond the derivative itself, so it is
    always computed (one compiled signature instead of two keeps the cold start short).
    """
    m = p[P_M]
    r = p[P_R]
    k = p[P_K]
    v = y[S_V]
    wf = y[S_WF]
    wr = y[S_WR]
    z = y[S_Z]
    v_ref, a_ref, j_ref = reference(t, tr, segment)
    # controller: feedforward M a* (+ FDR(V*)) plus PI on the speed error
    th_ref = _tanh(v_ref / p[P_VSMOOTH])
    f_all = m * a_ref + p[P_KP] * (v_ref - v) + p[P_KI] * z
    if p[P_FF] > 0.0:
        f_all += p[P_F0] * th_ref + p[P_B] * v_ref
    if a_ref < 0.0:
        lam = -p[P_SLIP]
    elif a_ref > 0.0:
        lam = p[P_SLIP]
    else:
        lam = 0.0
    # torque reference (26), per motor; the motors track it exactly
    tq_f = r * 0.5 * (1.0 - k) * f_all + p[P_JF] * a_ref * (1.0 + lam) / r
    tq_r = r * 0.5 * k * f_all + p[P_JR] * a_ref * (1.0 + lam) / r
    # tires
    sf, dsf_dv, dsf_dw = _slip(v, wf, r, p[P_VFLOOR])
    sr, dsr_dv, dsr_dw = _slip(v, wr, r, p[P_VFLOOR])
    muf, dmuf = magic_formula(sf, p[P_MFB], p[P_MFC], p[P_MFD], p[P_MFE])
    mur, dmur = magic_formula(sr, p[P_MFB], p[P_MFC], p[P_MFD], p[P_MFE])
    fx_f = p[P_NF] * muf
    fx_r = p[P_NR] * mur
    th = _tanh(v / p[P_VSMOOTH])
    f_dr = p[P_F0] * th + p[P_B] * v
    p_f = 2.0 * (tq_f * wf + p[P_CF] * tq_f * tq_f)
    p_r = 2.0 * (tq_r * wr + p[P_CR] * tq_r * tq_r)

    dy[S_V] = (2.0 * (fx_f + fx_r) - f_dr) / m
    dy[S_WF] = (tq_f - r * fx_f) / p[P_JF]
    dy[S_WR] = (tq_r - r * fx_r) / p[P_JR]
    dy[S_Z] = v_ref - v
    dy[S_X] = v
    dy[S_EREG] = -(p_f + p_r)
    dy[S_ECU] = 2.0 * (p[P_CF] * tq_f * tq_f + p[P_CR] * tq_r * tq_r)
    dy[S_ESLIP] = 2.0 * (fx_f * (r * wf - v) + fx_r * (r * wr - v))
    dy[S_ERES] = f_dr * v

    alg[A_VREF] = v_ref
    alg[A_AREF] = a_ref
    alg[A_SLIP_F] = sf
    alg[A_SLIP_R] = sr
    alg[A_FX_F] = fx_f
    alg[A_FX_R] = fx_r
    alg[A_T_F] = tq_f
    alg[A_T_R] = tq_r
    alg[A_P_F] = p_f
    alg[A_P_R] = p_r

    dfxf_dv = p[P_NF] * dmuf * dsf_dv
    dfxf_dw = p[P_NF] * dmuf * dsf_dw
    dfxr_dv = p[P_NR] * dmur * dsr_dv
    dfxr_dw = p[P_NR] * dmur * dsr_dw
    dfdr_dv = p[P_F0] * (1.0 - th * th) / p[P_VSMOOTH] + p[P_B]
    dtf_dv = -r * 0.5 * (1.0 - k) * p[P_KP]
    dtr_dv = -r * 0.5 * k * p[P_KP]
    dtf_dz = r * 0.5 * (1.0 - k) * p[P_KI]
    dtr_dz = r * 0.5 * k * p[P_KI]
    jac[0, 0] = (2.0 * (dfxf_dv + dfxr_dv) - dfdr_dv) / m
    jac[0, 1] = 2.0 * dfxf_dw / m
    jac[0, 2] = 2.0 * dfxr_dw / m
    jac[0, 3] = 0.0
    jac[1, 0] = (dtf_dv - r * dfxf_dv) / p[P_JF]
    jac[1, 1] = -r * dfxf_dw / p[P_JF]
    jac[1, 2] = 0.0
    jac[1, 3] = dtf_dz / p[P_JF]
    jac[2, 0] = (dtr_dv - r * dfxr_dv) / p[P_JR]
    jac[2, 1] = 0.0
    jac[2, 2] = -r * dfxr_dw / p[P_JR]
    jac[2, 3] = dtr_dz / p[P_JR]
    jac[3, 0] = -1.0
    jac[3, 1] = 0.0
    jac[3, 2] = 0.0
    jac[3, 3] = 0.0
    dfall_dt = m * j_ref + p[P_KP] * a_ref
    if p[P_FF] > 0.0:
        dfall_dt += (p[P_F0] * (1.0 - th_ref * th_ref) / p[P_VSMOOTH] + p[P_B]) * a_ref
    dfdt[0] = 0.0
    dfdt[1] = (r * 0.5 * (1.0 - k) * dfall_dt + p[P_JF] * j_ref * (1.0 + lam) / r) / p[P_JF]
    dfdt[2] = (r * 0.5 * k * dfall_dt + p[P_JR] * j_ref * (1.0 + lam) / r) / p[P_JR]
    dfdt[3] = a_ref


@njit(cache=True)
def _lu_factor(a, piv):
    """In-place LU factorisation with partial pivoting of a small square matrix."""
    n = a.shape[0]
    for col in range(n):
        best = col
        for row in range(col + 1, n):
            if abs(a[row, col]) > abs(a[best, col]):
                best = row
        piv[col] = best
        if best != col:
            for j in range(n):
                tmp = a[col, j]
                a[col, j] = a[best, j]
                a[best, j] = tmp
        for row in range(col + 1, n):
            f = a[row, col] / a[col, col]
            a[row, col] = f
            for j in range(col + 1, n):
                a[row, j] -= f * a[col, j]


@njit(cache=True)
def _lu_solve(a, piv, b):
    """Solve in place for the first n entries of ``b`` with the factors of :func:`_lu_factor`."""
    n = a.shape[0]
    for i in range(n):
        j = piv[i]
        if j != i:
            tmp = b[i]
            b[i] = b[j]
            b[j] = tmp
    for i in range(n):
        for j in range(i):
            b[i] -= a[i, j] * b[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            b[i] -= a[i, j] * b[j]
        b[i] /= a[i, i]


# The first step of each segment is split geometrically: the torque command jumps at
# t = 0 and at t1, and the wheel-slip transient it starts lasts well under a millisecond
# at low speed.
FIRST_STEP_FRACTIONS = np.array([1 / 32, 1 / 32, 1 / 16, 1 / 8, 1 / 4, 1 / 2])
FIRST_STEP_CUMULATIVE = np.concatenate(([0.0], np.cumsum(FIRST_STEP_FRACTIONS)[:-1]))


def rows_needed(n1, n2):
    """Recorded samples of a run with n1 + n2 steps (see :func:`integrate_batch`)."""
    extra = len(FIRST_STEP_FRACTIONS) - 1
    return int(n1) + int(n2) + 1 + extra * (int(n1 > 0) + int(n2 > 0))


@njit(cache=True, nogil=True)
def integrate_batch(p_batch, tr_batch, y0_batch, n1_batch, n2_batch, hold_batch, offsets,
                    t_out, y_out, alg_out, record, final_out):
    """Integrate each run from t = 0 to t1 + hold in n1 + n2 ROS2 steps.

    A step boundary falls on t1, where the reference acceleration jumps to zero, and the
    first step of each segment is split (:data:`FIRST_STEP_FRACTIONS`). The final states
    go to ``final_out``; with ``record`` run i writes the time, state and algebraic
    outputs at every step boundary from row offsets[i] on into the flat arrays ``t_out``,
    ``y_out`` (N_STATES per row) and ``alg_out`` (N_ALG per row), :func:`rows_needed` rows. Releases
    the GIL, so that threads can share the runs out. (One function rather than a loop
    around a per-run one: numba compiles each function separately, and the cold start
    is what a user waits for.)
    """
    f1 = np.empty(N_STATES)
    f2 = np.empty(N_STATES)
    k1 = np.empty(N_STATES)
    k2 = np.empty(N_STATES)
    y2 = np.empty(N_STATES)
    alg = np.empty(N_ALG)
    alg2 = np.empty(N_ALG)
    jac = np.empty((N_STIFF, N_STIFF))
    dfdt = np.empty(N_STIFF)
    jac2 = np.empty((N_STIFF, N_STIFF))  # stage 2 must not overwrite jac, dfdt
    dfdt2 = np.empty(N_STIFF)
    w = np.empty((N_STIFF, N_STIFF))
    piv = np.empty(N_STIFF, dtype=np.int64)
    n_first = FIRST_STEP_FRACTIONS.shape[0]
    for run in range(p_batch.shape[0]):
        y = np.empty(N_STATES)
        for j in range(N_STATES):
            y[j] = y0_batch[run, j]
        p = p_batch[run]
        tr = tr_batch[run]
        n1 = n1_batch[run]
        n2 = n2_batch[run]
        hold_s = hold_batch[run]
        t1 = tr[T_T1]
        row = offsets[run]
        for segment in range(2):
            n = n1 if segment == 0 else n2
            if n == 0:
                continue
            t_start = 0.0 if segment == 0 else t1
            h_seg = (t1 if segment == 0 else hold_s) / n
            for i in range(n + n_first - 1):
                # the first n_first steps together make up the segment's first step
                if i < n_first:
                    h = h_seg * FIRST_STEP_FRACTIONS[i]
                    t = t_start + h_seg * (FIRST_STEP_CUMULATIVE[i])
                else:
                    h = h_seg
                    t = t_start + (i - n_first + 1) * h_seg
                evaluate(t, y, p, tr, segment, f1, alg, jac, dfdt)
                if record:
                    t_out[row] = t
                    for j in range(N_STATES):
                        y_out[row * N_STATES + j] = y[j]
                    for j in range(N_ALG):
                        alg_out[row * N_ALG + j] = alg[j]
                    row += 1
                # ROS2: (I − γhJ) k1 = f + γh ft;  (I − γhJ) k2 = f(t+h, y+h k1) − 2 k1 − γh ft
                for a in range(N_STIFF):
                    for b in range(N_STIFF):
                        w[a, b] = -GAMMA * h * jac[a, b]
                    w[a, a] += 1.0
                _lu_factor(w, piv)
                for j in range(N_STATES):
                    k1[j] = f1[j]
                for j in range(N_STIFF):
                    k1[j] += GAMMA * h * dfdt[j]
                _lu_solve(w, piv, k1)
                for j in range(N_STATES):
                    y2[j] = y[j] + h * k1[j]
                evaluate(t + h, y2, p, tr, segment, f2, alg2, jac2, dfdt2)
                for j in range(N_STATES):
                    k2[j] = f2[j] - 2.0 * k1[j]
                for j in range(N_STIFF):
                    k2[j] -= GAMMA * h * dfdt[j]
                _lu_solve(w, piv, k2)
                for j in range(N_STATES):
                    y[j] += h * (1.5 * k1[j] + 0.5 * k2[j])
        if record:
            last = 1 if n2 > 0 else 0
            t_end = t1 + hold_s if n2 > 0 else t1
            evaluate(t_end, y, p, tr, last, f1, alg, jac, dfdt)
            t_out[row] = t_end
            for j in range(N_STATES):
                y_out[row * N_STATES + j] = y[j]
            for j in range(N_ALG):
                alg_out[row * N_ALG + j] = alg[j]
        for j in range(N_STATES):
            final_out[run, j] = y[j]
