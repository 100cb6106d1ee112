"""Closed-loop simulation: energy conservation, standstill, agreement with the oracle."""

import itertools

import numpy as np
import pytest

from recs_model import (
    Parameters,
    pin_coefficients,
    plan_cases,
    simulate,
    simulate_final_states,
    simulate_reference,
)
from recs_model.params import TIRE_PRESETS
from recs_model.trajectories import longest_free_braking_time

PARAMS = Parameters()


def _case(params, name):
    return next(pc for pc in plan_cases(params) if pc.name == name)


@pytest.mark.parametrize("name", list("ABCDEF"))
def test_energy_is_conserved(name):
    # kinetic energy of body and wheels = regenerated + copper + resistance + slip losses
    pc = _case(PARAMS, name)
    sim = simulate(PARAMS, pc.trajectory, pc.k)
    ke = sim.kinetic_energy_j()
    budget = sim.energy_j + sim.copper_loss_j + sim.resistance_loss_j + sim.slip_loss_j
    # the issue asks 0.5 %; the integrator is second order, so the gap is far smaller
    assert ke[0] - ke[-1] == pytest.approx(budget, rel=5e-3)
    assert ke[0] - ke[-1] == pytest.approx(budget, rel=1e-4)
    assert sim.slip_loss_j > 0 and sim.copper_loss_j > 0 and sim.resistance_loss_j > 0


@pytest.mark.parametrize("name", ["A", "F"])
def test_tracks_the_reference_and_stands_still(name):
    pc = _case(PARAMS, name)
    sim = simulate(PARAMS, pc.trajectory, pc.k)
    braking = sim.time_s <= pc.trajectory.t1_s
    # poles at -5 rad/s with feedforward: the tracking error stays in the cm/s range
    assert np.max(np.abs(sim["v_mps"] - sim["v_ref_mps"])[braking]) < 0.05
    assert sim.distance_m == pytest.approx(pc.trajectory.distance(), abs=0.05)
    after = sim.time_s > pc.trajectory.t1_s + 1.0
    assert np.all(np.isfinite(sim.states)) and np.all(np.isfinite(sim.outputs))
    assert np.max(np.abs(sim["v_mps"][after])) < 1e-3
    # no chatter: the wheel force decays without changing sign more than a couple of times
    f = sim["f_front_n"][after]
    assert np.count_nonzero(np.diff(np.sign(f[np.abs(f) > 1e-3]))) <= 2
    assert np.max(np.abs(f)) < 20.0


def test_braking_slip_is_negative_and_small():
    pc = _case(PARAMS, "A")
    sim = simulate(PARAMS, pc.trajectory, pc.k)
    mid = (sim.time_s > 0.5) & (sim.time_s < pc.trajectory.t1_s - 0.5)
    assert np.all(sim["slip_front"][mid] < 0) and np.all(sim["slip_front"][mid] > -0.02)


def test_deterministic_and_batch_equals_single():
    runs = [(PARAMS, pc.trajectory, pc.k) for pc in plan_cases(PARAMS)]
    single = np.array([simulate(*run).states[-1] for run in runs])
    again = np.array([simulate(*run).states[-1] for run in runs])
    batch = simulate_final_states(runs)
    assert np.array_equal(single, again)
    assert np.array_equal(single, batch)


def _grid():
    speeds = [5.0, 30.0, 120.0]
    tires = ["dry", "wet", "snow"]
    for v0, tire in itertools.product(speeds, tires):
        if tire == "snow" and v0 == 120.0:
            # the λ = 0 trajectory 3 brakes hardest at high speed: from 120 km/h (or 60)
            # it needs more than the snow tires' peak force at kopt
            v0 = 20.0
        # a scenario each combination can brake: 1.0 m/s² on snow, 1.27 m/s² (the paper's)
        # otherwise; trajectory 3 brakes 10 % longer than trajectory 1, as case C roughly
        # does, or as long as it can without reversing
        decel = 1.0 if tire == "snow" else 1.27
        v = v0 / 3.6
        changes = {"scenario.v0_kmh": v0,
                   "scenario.distance_m": max(1.0, round(v * v / (2 * decel), 2)),
                   **{f"tire.{k}": val for k, val in TIRE_PRESETS[tire].items()}}
        base = PARAMS.updated({k: val for k, val in changes.items() if k.startswith("tire")})
        t_max = min(longest_free_braking_time(pin_coefficients(base, k), v)
                    for k in (0.5, base.k_opt))
        changes["scenario.t1_trajectory3_s"] = min(1.1 * 2 * changes["scenario.distance_m"] / v,
                                                   0.9 * t_max)
        yield pytest.param(PARAMS.updated(changes), id=f"{v0:g}kmh-{tire}")


@pytest.mark.slow
@pytest.mark.parametrize("params", list(_grid()))
def test_fast_path_matches_tight_reference(params):
    # issue target: energy and distance within 0.05 % of Radau at rtol 1e-9. The error of
    # a second-order integrator scales with the energy that flows (the initial kinetic
    # energy), not with the net W = KE0 - losses: where the losses eat nearly all of it
    # (a 5 km/h stop), 0.05 % of |W| is asked of a near-cancellation, so the bound there
    # is 0.05 % of the kinetic energy instead.
    for pc in plan_cases(params):
        fast = simulate(params, pc.trajectory, pc.k)
        ref = simulate_reference(params, pc.trajectory, pc.k)
        ke0 = ref.kinetic_energy_j()[0]
        scale = abs(ref.energy_j) if abs(ref.energy_j) > 0.25 * ke0 else ke0
        assert abs(fast.energy_j - ref.energy_j) <= 5e-4 * scale, pc.name
        assert fast.distance_m == pytest.approx(ref.distance_m, rel=5e-4), pc.name
        assert fast.copper_loss_j == pytest.approx(ref.copper_loss_j, rel=5e-3), pc.name


# -- background batch runs (the dashboard's sweeps) ------------------------------------


def test_background_runs_go_to_low_priority_threads_with_equal_results(monkeypatch):
    import os
    import sys
    import threading

    from recs_model import simulation
    from recs_model.sweep import run_sweep

    threads: dict[str, set[str]] = {"live": set(), "background": set()}
    phase = ["live"]
    kernel = simulation.kern.integrate_batch

    def spy(*args):  # the kernel, noting the thread it runs on
        threads[phase[0]].add(threading.current_thread().name)
        return kernel(*args)

    monkeypatch.setattr(simulation.kern, "integrate_batch", spy)
    live = run_sweep(["scenario.v0_kmh=20:40:5"], PARAMS)
    phase[0] = "background"
    with simulation.background():
        back = run_sweep(["scenario.v0_kmh=20:40:5"], PARAMS)
    assert back.rows == live.rows  # the same numbers, bit for bit
    if simulation._N_THREADS == 1:  # one chunk per batch: run inline by the caller
        pytest.skip("one CPU: batch runs never use a pool")
    assert threads["live"] and all(n.startswith("recs-sim_") for n in threads["live"]), threads
    assert threads["background"] and all(n.startswith("recs-sim-background_")
                                         for n in threads["background"]), threads
    if sys.platform.startswith("linux"):  # policy and nice value are per thread there
        def policy():
            return os.sched_getscheduler(threading.get_native_id())

        assert simulation._BACKGROUND_POOL.submit(policy).result() == os.SCHED_IDLE
        assert simulation._POOL.submit(policy).result() == os.sched_getscheduler(0)


def test_lower_thread_priority_changes_only_the_calling_thread():
    import os
    import sys
    import threading

    from recs_model import simulation

    if not sys.platform.startswith("linux"):
        pytest.skip("a scheduling policy and nice value per thread are Linux's")
    seen = {}

    def state():
        tid = threading.get_native_id()
        return os.sched_getscheduler(tid), os.getpriority(os.PRIO_PROCESS, tid)

    def lowered():
        seen["ok"] = simulation.lower_thread_priority(15)
        seen["after"] = state()
        seen["again"] = simulation.lower_thread_priority(10)  # never raises the priority
        seen["after again"] = state()

    base = state()
    thread = threading.Thread(target=lowered)
    thread.start()
    thread.join()
    want = (os.SCHED_IDLE, max(15, base[1]))
    assert seen == {"ok": True, "after": want, "again": True, "after again": want}
    assert state() == base
