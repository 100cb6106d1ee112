"""Edges of the powertrain model that benchmarks/mutation.py found untested (survivors of
its run on recs_model/physics/powertrain.py, 2026-12-17): the battery's bounds, the state
of charge at the end and out of its range, and a coast that comes to rest."""

from __future__ import annotations

import numpy as np
import pytest
from test_powertrain import car

from recs_model.cycles import DriveCycle, load_cycle
from recs_model.physics.powertrain import BatteryModel, coast_down, simulate_powertrain


def battery(**changes) -> BatteryModel:
    base = dict(voc_v=350.0, resistance_ohm=0.05, usable_kwh=60.0, charge_limit_w=150e3,
                discharge_limit_w=200e3)
    return BatteryModel(**{**base, **changes})


def test_the_state_of_charge_may_start_at_either_bound_and_no_further():
    assert battery(initial_soc=0.0).initial_soc == 0.0
    assert battery(initial_soc=1.0).initial_soc == 1.0
    for bad in (-1e-12, 1.0 + 1e-12):
        with pytest.raises(ValueError, match="initial_soc"):
            battery(initial_soc=bad)


def test_the_discharge_limit_must_lie_below_the_matched_load_power():
    # Voc²/(4R) = 350² / 0.2 = 612.5 kW: the most a battery of that R gives at all
    assert battery().max_power_w == pytest.approx(612.5e3, rel=1e-15)
    with pytest.raises(ValueError, match="matched-load"):
        battery(discharge_limit_w=612.5e3)
    assert battery(discharge_limit_w=612.4e3).discharge_limit_w == 612.4e3
    assert battery(resistance_ohm=0.0, discharge_limit_w=1e9).max_power_w == np.inf


def test_the_current_at_the_matched_load_power_is_voc_over_2r():
    bat = battery()
    assert bat.current_a(bat.max_power_w) == pytest.approx(350.0 / 0.1, rel=1e-12)
    # (past it no current gives the power: the root is clipped, never NaN)
    assert np.isfinite(bat.current_a(1.01 * bat.max_power_w))


def test_soc_end_is_the_last_state_of_charge_of_the_trace():
    res = simulate_powertrain(car(), load_cycle("udds"))
    assert res.soc_end == res.soc[-1] and res.soc_end < res.soc[0]


@pytest.mark.parametrize("initial_soc, where", [(0.001, "empty"), (0.999, "full")])
def test_a_state_of_charge_that_leaves_0_1_on_one_side_is_refused(initial_soc, where):
    # a 25 m/s cruise only discharges; a steady descent at 25 m/s only charges
    cruise = DriveCycle("cruise", np.array([0.0, 600.0]), np.full(2, 25.0))
    vehicle = car(battery=battery(usable_kwh=0.5, initial_soc=initial_soc))
    if where == "empty":
        with pytest.raises(ValueError, match="state of charge leaves"):
            simulate_powertrain(vehicle, cruise)
    else:
        with pytest.raises(ValueError, match="state of charge leaves"):
            simulate_powertrain(vehicle, cruise, grade=-0.08)


def test_a_coast_that_comes_to_rest_stays_at_rest():
    t, v = coast_down(car(), 2.0, 120.0, step_s=0.1)
    stopped = np.flatnonzero(v == 0.0)
    assert stopped.size and t[stopped[0]] < 60.0  # 2 m/s against ~150 N stops in ~30 s
    assert np.all(v[stopped[0]:] == 0.0)


def test_braking_is_split_by_the_rear_share():
    # (both axles alike: their motors' torques stand as the shares where neither is at
    # its limit; with rear_share 0.5 a swapped share could not show)
    rear = 0.7
    res = simulate_powertrain(car(rear_share=rear), load_cycle("udds"))
    gentle = (res.wheel_power_w < 0.0) & (np.abs(res.accel_mps2) < 0.3) & (
        res.motor_torque_nm[0] < -1.0)
    assert gentle.sum() > 50
    ratio = res.motor_torque_nm[1, gentle] / res.motor_torque_nm[0, gentle]
    np.testing.assert_allclose(ratio, rear / (1.0 - rear), rtol=1e-9)
