"""The vehicle library: EPA 2022 test vehicles (and the paper's car) as :class:`VehicleSpec`.

``assets/vehicles/epa_2022.csv`` gives each car's road-load targets A, B, C, its
equivalent test weight, drive and measured energy from the wall on UDDS and HWFET
(see ``assets/vehicles/README.md``). Everything else the powertrain model needs comes
from a **stated rule** scaled from the car's ratings (test weight, drive, and FASTSim's
``mc_max_kw``, ``ess_max_kwh``, ``aux_kw``, ``wheel_radius_m``, … where the car joins a
FASTSim BEV): each rule is one function below (``rule_*``) whose docstring names its
source, and each is listed in the README's "Assumptions that fill the gaps". No rule is
fitted to EPA's measured figures. Every value can be overridden,
``spec.with_overrides({"aux_w": 400})`` (validated), and
:attr:`VehicleSpec.sources` says where each value came from.

Examples
--------
>>> from recs_model.vehicles import find_vehicle
>>> spec = find_vehicle("model 3 rwd")
>>> spec.name, spec.drive
('2022 Tesla Model 3 RWD', 'RWD')
"""

from __future__ import annotations

import csv
import difflib
import io
import math
from functools import lru_cache
from importlib import resources
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .params import Parameters
from .physics.powertrain import AxleDrive, BatteryModel, MotorModel, PowertrainVehicle
from .units import KMH_PER_MPS, rpm_to_rad_s

if TYPE_CHECKING:
    from .cycles import CycleResult

# --------------------------------------------------------------------------------------
# units of energy per distance

KWH_PER_GALLON_EQUIVALENT = 33.705
"""EPA's energy content of a gallon of gasoline for MPGe [kWh/gal]."""

KM_PER_MILE = 1.609344


def mpge_to_kwh_per_100km(mpge: float) -> float:
    """Miles per gallon equivalent → kWh/100 km: 100 × 33.705 / 1.609344 / MPGe."""
    return 100.0 * KWH_PER_GALLON_EQUIVALENT / KM_PER_MILE / mpge


def kwh_per_100km_to_mpge(kwh_per_100km: float) -> float:
    """kWh/100 km → miles per gallon equivalent (the inverse of
    :func:`mpge_to_kwh_per_100km`)."""
    return 100.0 * KWH_PER_GALLON_EQUIVALENT / KM_PER_MILE / kwh_per_100km


def kwh_per_100mi_to_kwh_per_100km(kwh_per_100mi: float) -> float:
    """kWh/100 mi → kWh/100 km (÷ 1.609344)."""
    return kwh_per_100mi / KM_PER_MILE


def kwh_per_100km_to_kwh_per_100mi(kwh_per_100km: float) -> float:
    """kWh/100 km → kWh/100 mi (× 1.609344)."""
    return kwh_per_100km * KM_PER_MILE


# --------------------------------------------------------------------------------------
# the rules that fill the gaps (each: its source in the docstring and in the README)

FASTSIM_MODERN_MOTOR_MAP = (
    (0.02, 0.04, 0.06, 0.08, 0.10, 0.20, 0.40, 0.60, 0.80, 1.00),
    (0.86, 0.88, 0.90, 0.91, 0.92, 0.94, 0.95, 0.95, 0.94, 0.93),
)
"""FASTSim's motor-and-inverter efficiency against output power / peak power of its 2022
BEVs (``mc_pwr_out_perc``, ``mc_eff_map`` of "2022 Tesla Model Y RWD", "2022 MINI
Cooper SE Hardtop 2 door", "2022 Ford F-150 Lightning 4WD" in FASTSim_py_veh_db.csv,
fastsim 2.1.5; the 0 % point left out)."""


def _fastsim_rows() -> list[dict[str, str]]:
    text = resources.files("assets").joinpath("vehicles", "fastsim_bevs.csv").read_text(
        encoding="utf-8")
    return list(csv.DictReader(io.StringIO(text)))


def _median(values: list[float]) -> float:
    values = sorted(values)
    n = len(values)
    return values[n // 2] if n % 2 else 0.5 * (values[n // 2 - 1] + values[n // 2])


@lru_cache(maxsize=1)
def fastsim_medians() -> dict[str, float]:
    """Medians over the FASTSim BEVs of ``assets/vehicles/fastsim_bevs.csv``: motor power
    and battery energy per kg (rows with ``veh_override_kg``), battery power over motor
    power (rows whose ``ess_max_kw`` is a real figure, below FASTSim's 1000 kW
    placeholder), wheel radius, wheelbase, |``veh_cg_m``| and ``aux_kw`` (all rows)."""
    rows = _fastsim_rows()

    def col(row, name):
        return float(row[name]) if row[name] else math.nan

    with_mass = [r for r in rows if r["veh_override_kg"]]
    return {
        "motor_kw_per_kg": _median([col(r, "mc_max_kw") / col(r, "veh_override_kg")
                                    for r in with_mass]),
        "battery_kwh_per_kg": _median([col(r, "ess_max_kwh") / col(r, "veh_override_kg")
                                       for r in with_mass]),
        "battery_kw_per_motor_kw": _median([col(r, "ess_max_kw") / col(r, "mc_max_kw")
                                            for r in rows if col(r, "ess_max_kw") < 1000.0]),
        "wheel_radius_m": _median([col(r, "wheel_radius_m") for r in rows]),
        "wheelbase_m": _median([col(r, "wheel_base_m") for r in rows]),
        "cg_height_m": _median([abs(col(r, "veh_cg_m")) for r in rows]),
        "aux_kw": _median([col(r, "aux_kw") for r in rows]),
    }


def rule_motor_power_w(test_mass_kg: float, fastsim_mc_max_kw: float | None) -> float:
    """Total traction motor power [W]: FASTSim's ``mc_max_kw`` where the car joins one,
    else the test weight × the median kW/kg of the FASTSim BEVs (0.098 kW/kg).

    Source: NREL FASTSim vehicle database (fastsim 2.1.5), ``mc_max_kw`` /
    ``veh_override_kg``, median of the 16 BEVs with a mass.
    """
    if fastsim_mc_max_kw is not None:
        return 1000.0 * fastsim_mc_max_kw
    return 1000.0 * fastsim_medians()["motor_kw_per_kg"] * test_mass_kg


def rule_power_split(drive: str) -> tuple[float, float]:
    """Shares of the motor power on the front and rear axle: FWD (1, 0), RWD (0, 1),
    AWD and 4WD (½, ½).

    Source: the drive code of the EPA Test Car List; for two driven axles equal motors,
    the paper's baseline (k = 0.5, its case A).
    """
    if drive == "FWD":
        return 1.0, 0.0
    if drive == "RWD":
        return 0.0, 1.0
    return 0.5, 0.5


def rule_rear_share(front_power_w: float, rear_power_w: float) -> float:
    """k, the rear share of the wheel force: P_rear / (P_front + P_rear).

    Source: the paper's optimum kopt = cf/(cf + cr) (eq. 19) for motors whose copper
    loss coefficients at the wheel scale as 1/P (:func:`rule_loss_fractions` with the
    same base speed on both axles); 0 or 1 with one driven axle.
    """
    return rear_power_w / (front_power_w + rear_power_w)


TOP_SPEED_KMH = 180.0
MOTOR_MAX_SPEED_RPM = 12000.0
FIELD_WEAKENING_RATIO = 3.0


def rule_top_speed_kmh() -> float:
    """Top speed of the car, 180 km/h (where the motor reaches its top speed).

    Source: manufacturers' data of 2022 BEVs, typically 160–250 km/h (e.g. Ford Mustang
    Mach-E 180 km/h, Hyundai Ioniq 5 185 km/h); only sets the reduction ratio, and the
    cycles validated (UDDS 91 km/h, HWFET 97 km/h) stay below it.
    """
    return TOP_SPEED_KMH


def rule_motor_max_speed_rpm() -> float:
    """Top speed of the motors, 12 000 rpm.

    Source: manufacturers' data of 2010s–2020s traction motors, 8 800–18 000 rpm
    (Chevrolet Bolt 8 810 rpm, Nissan LEAF 10 390 rpm, Tesla Model 3 about 18 000 rpm);
    the ratio follows from it, and the energies do not depend on it (the losses at the
    wheel scale with the base *vehicle* speed only).
    """
    return MOTOR_MAX_SPEED_RPM


def rule_field_weakening_ratio() -> float:
    """Top speed over base speed of the motors (constant-power range), 3.

    Source: usual for interior-PM traction motors, 2–4 (Bolt: 150 kW / 360 N m → base
    3 980 rpm of 8 810, 2.2; LEAF 80 kW / 254 N m → 3 010 of 10 390 rpm, 3.5).
    """
    return FIELD_WEAKENING_RATIO


def rule_gear_ratio(wheel_radius_m: float, top_speed_kmh: float,
                    motor_max_speed_rpm: float) -> float:
    """Reduction ratio: the motor's top speed at the car's top speed, ω_max r / v_top.

    Source: definition (a single-speed reduction, as in every car of the list but the
    Porsche Taycan's two-speed rear axle).
    """
    return rpm_to_rad_s(motor_max_speed_rpm) * wheel_radius_m / (top_speed_kmh / KMH_PER_MPS)


def rule_gear_efficiency() -> float:
    """Efficiency of the reduction and differential, 0.98, both directions.

    Source: FASTSim's ``trans_eff`` of its BEVs (0.98 for all but two of the 22; the
    column is not in ``fastsim_bevs.csv``, read from FASTSim_py_veh_db.csv).
    """
    return 0.98


def rule_loss_fractions() -> tuple[float, float]:
    """(inverter, copper) loss at base speed as fractions of the motor's peak power, for
    T = x Tmax: loss = (f_i x + f_c x²) Pmax, i.e. k_i = f_i ω_base and
    c = f_c Pmax / Tmax² (≈ 0.034, 0.040).

    Source: least squares of f_i x + f_c x² on the losses x (1/η − 1) of FASTSim's motor
    map of its 2022 BEVs (:data:`FASTSIM_MODERN_MOTOR_MAP`) at x ≥ 20 %, read as the
    map at base speed; below 20 % the map's losses fall to a constant that is a spin
    loss, which a car's coast-down road load holds already.
    """
    xs, eff = FASTSIM_MODERN_MOTOR_MAP
    pts = [(x, x * (1.0 / e - 1.0)) for x, e in zip(xs, eff, strict=True) if x >= 0.2]
    s11 = sum(x * x for x, _ in pts)
    s12 = sum(x**3 for x, _ in pts)
    s22 = sum(x**4 for x, _ in pts)
    b1 = sum(x * y for x, y in pts)
    b2 = sum(x * x * y for x, y in pts)
    det = s11 * s22 - s12 * s12
    return (b1 * s22 - b2 * s12) / det, (s11 * b2 - s12 * b1) / det


def rule_battery_kwh(test_mass_kg: float, fastsim_ess_max_kwh: float | None) -> float:
    """Usable battery energy [kWh]: FASTSim's ``ess_max_kwh`` where joined, else the test
    weight × the FASTSim BEVs' median kWh/kg (0.034).

    Source: NREL FASTSim vehicle database, ``ess_max_kwh`` / ``veh_override_kg``.
    Only the state of charge depends on it.
    """
    if fastsim_ess_max_kwh is not None:
        return fastsim_ess_max_kwh
    return fastsim_medians()["battery_kwh_per_kg"] * test_mass_kg


BATTERY_CELLS_IN_SERIES = 96
CELL_VOLTAGE_V = 3.7


def rule_battery_voltage_v() -> float:
    """Open-circuit voltage, 96 cells in series × 3.7 V = 355 V.

    Source: the usual 400-V-class pack (e.g. Tesla Model 3 and Chevrolet Bolt, 96s; a
    Li-ion NMC cell's nominal 3.6–3.7 V). The energies do not depend on it (the
    resistance is set from a loss fraction below); 800-V cars differ only in the
    current reported.
    """
    return BATTERY_CELLS_IN_SERIES * CELL_VOLTAGE_V


BATTERY_LOSS_AT_1C = 1.0 - math.sqrt(0.97)


def rule_battery_resistance_ohm(voc_v: float, usable_kwh: float) -> float:
    """Internal resistance whose loss R I² is 1 − √0.97 ≈ 1.5 % of the power at a 1 C
    discharge: R = 0.0151 Voc² / P_1C, P_1C = usable kWh × 1 kW.

    Source: FASTSim's ``ess_round_trip_eff`` = 0.97 of every BEV, read as one way √0.97
    at 1 C (FASTSim itself applies it at every power).
    """
    return BATTERY_LOSS_AT_1C * voc_v**2 / (1000.0 * usable_kwh)


def rule_battery_power_w(motor_power_w: float) -> float:
    """Charge and discharge power limit [W]: the FASTSim BEVs' median ``ess_max_kw`` /
    ``mc_max_kw`` (1.06) × the motor power.

    Source: NREL FASTSim vehicle database (rows with a real ``ess_max_kw``); FASTSim
    uses one limit both ways.
    """
    return fastsim_medians()["battery_kw_per_motor_kw"] * motor_power_w


def rule_aux_w(fastsim_aux_kw: float | None) -> float:
    """Auxiliary load [W]: FASTSim's ``aux_kw`` where joined, else its median, 250 W.

    Source: NREL FASTSim vehicle database (0.2–0.25 kW for every BEV).
    """
    return 1000.0 * (fastsim_aux_kw if fastsim_aux_kw is not None
                     else fastsim_medians()["aux_kw"])


def rule_charger_efficiency() -> float:
    """Wall to battery, 0.86.

    Source: FASTSim's ``chg_eff`` (fastsim/parameters.py: "charger efficiency for
    PEVs", 0.86).
    """
    return 0.86


def rule_wheel_radius_m(fastsim_wheel_radius_m: float | None) -> float:
    """Rolling radius [m]: FASTSim's ``wheel_radius_m`` where joined, else the FASTSim
    BEVs' median (0.336 m). Source: NREL FASTSim vehicle database. Sets the motor speeds
    only (the ratio follows it)."""
    if fastsim_wheel_radius_m is not None:
        return fastsim_wheel_radius_m
    return fastsim_medians()["wheel_radius_m"]


def rule_wheelbase_m() -> float:
    """Wheelbase, the FASTSim BEVs' median ``wheel_base_m`` (2.69 m). Source: NREL
    FASTSim vehicle database. Not used by the energy model."""
    return fastsim_medians()["wheelbase_m"]


def rule_cg_height_m() -> float:
    """Height of the centre of gravity, the FASTSim BEVs' median |``veh_cg_m``| (0.53 m).
    Source: NREL FASTSim vehicle database. Not used by the powertrain model; the closed
    loop's load transfer (:func:`vehicle_parameters`) uses it."""
    return fastsim_medians()["cg_height_m"]


def rule_wheel_inertia_kgm2() -> float:
    """Rotational inertia of one wheel with its share of the drive [kg m²]: 1.25, the
    paper's measured wheel with its in-wheel motor (Table I: 1.24 front, 1.26 rear).
    Source: Harada & Fujimoto 2014, Table I (an assumption for other cars; only the
    closed loop's wheel dynamics see it: the body mass is reduced by 4 J/r² so that the
    inertia of the whole car stays the dynamometer's test weight)."""
    return 1.25


def rule_front_load_share() -> float:
    """Share of the static weight on the front axle [–]: 0.5. Source: none published in
    the Test Car List or FASTSim's database (FASTSim's ``veh_cg_m`` gives no
    longitudinal position); an assumption, overridable with ``--set vehicle.lf_m=…``
    (lf = l × rear share of the weight)."""
    return 0.5


# --------------------------------------------------------------------------------------
# the spec

Drive = Literal["FWD", "RWD", "AWD", "4WD"]


def _f(unit: str, description: str, **kw) -> Any:
    return Field(description=description, json_schema_extra={"unit": unit}, **kw)


class VehicleSpec(BaseModel):
    """One car of the library, everything the powertrain model needs (SI).

    Fields EPA publishes are copied from the Test Car List; the others come from the
    ``rule_*`` functions of this module (see :attr:`sources`). Derived quantities (the
    reduction ratios, the motors' torque limits and loss constants) are properties, so
    an override of a rating moves them with it; the ``*_override`` fields set one of them
    directly.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False,
                              revalidate_instances="always")

    name: str
    make: str = ""
    model: str = ""
    test_vehicle_id: str = ""
    vehicle_type: str = ""
    drive: Drive
    a_n: float = _f("N", "road-load target A")
    b_n_per_mps: float = _f("N/(m/s)", "road-load target B (may be negative)")
    c_n_per_mps2: float = _f("N/(m/s)²", "road-load target C", ge=0.0)
    test_mass_kg: float = _f("kg", "equivalent test weight (grade force)", gt=0.0)
    inertia_mass_kg: float = _f("kg", "mass for the inertia force, rotating parts included "
                                "(EPA: the test weight)", gt=0.0)
    udds_kwh_per_100km: float | None = _f("kWh/100 km", "measured, UDDS, from the wall",
                                          default=None)
    hwfet_kwh_per_100km: float | None = _f("kWh/100 km", "measured, HWFET, from the wall",
                                           default=None)
    data_flag: str = ""
    fastsim_name: str = ""

    wheel_radius_m: float = _f("m", "rolling radius", gt=0.05, le=1.0)
    wheelbase_m: float = _f("m", "wheelbase", gt=0.5, le=6.0)
    cg_height_m: float = _f("m", "height of the centre of gravity", ge=0.0, le=3.0)
    top_speed_kmh: float = _f("km/h", "car's top speed (motor at its top speed)", gt=0.0)
    motor_max_speed_rpm: float = _f("rpm", "motors' top speed", gt=0.0)
    field_weakening_ratio: float = _f("–", "motor top speed / base speed", ge=1.0)
    motor_power_front_w: float = _f("W", "front axle's motor power (all its motors)", ge=0.0)
    motor_power_rear_w: float = _f("W", "rear axle's motor power (all its motors)", ge=0.0)
    motors_front: int = _f("–", "1 central motor or 2 wheel motors", default=1, ge=1, le=2)
    motors_rear: int = _f("–", "1 central motor or 2 wheel motors", default=1, ge=1, le=2)
    rear_share: float = _f("–", "k, rear share of the wheel force", ge=0.0, le=1.0)
    gear_efficiency: float = _f("–", "reduction and differential", gt=0.0, le=1.0)
    inverter_loss_fraction: float = _f("–", "inverter loss at base speed and full torque "
                                       "/ peak power", ge=0.0)
    copper_loss_fraction: float = _f("–", "copper loss at base speed and full torque / "
                                     "peak power", ge=0.0)
    iron_loss_fraction: float = _f("–", "iron/friction loss k_h ω at base speed / peak "
                                   "power (0: the spin losses are in the road load)",
                                   default=0.0, ge=0.0)
    windage_loss_fraction: float = _f("–", "iron/windage loss k_e ω² at base speed / peak "
                                      "power", default=0.0, ge=0.0)
    loss_scale: float = _f("–", "multiplies the motors' losses (copper, inverter, iron)",
                           default=1.0, ge=0.0)
    battery_voc_v: float = _f("V", "open-circuit voltage", gt=0.0)
    battery_resistance_ohm: float = _f("Ω", "internal resistance", ge=0.0)
    battery_usable_kwh: float = _f("kWh", "usable energy", gt=0.0)
    battery_charge_limit_w: float = _f("W", "largest charging power", gt=0.0)
    battery_discharge_limit_w: float = _f("W", "largest discharging power", gt=0.0)
    initial_soc: float = _f("–", "state of charge at the start", default=0.9, ge=0.0, le=1.0)
    aux_w: float = _f("W", "constant auxiliary load", ge=0.0)
    charger_efficiency: float = _f("–", "wall to battery", gt=0.0, le=1.0)

    gear_ratio_front_override: float | None = _f("–", "front ratio instead of the rule",
                                                 default=None, gt=0.0)
    gear_ratio_rear_override: float | None = _f("–", "rear ratio instead of the rule",
                                                default=None, gt=0.0)
    max_torque_front_override_nm: float | None = _f("N m", "front motor torque limit "
                                                    "instead of the rule", default=None,
                                                    gt=0.0)
    max_torque_rear_override_nm: float | None = _f("N m", "rear motor torque limit instead "
                                                   "of the rule", default=None, gt=0.0)
    copper_front_override_nm2: float | None = _f("W/(N m)²", "front c = R/Kt² per motor "
                                                 "instead of the rule", default=None, ge=0.0)
    copper_rear_override_nm2: float | None = _f("W/(N m)²", "rear c = R/Kt² per motor "
                                                "instead of the rule", default=None, ge=0.0)
    inverter_front_override_w_per_nm: float | None = _f("W/(N m)", "front k_i per motor "
                                                        "instead of the rule", default=None,
                                                        ge=0.0)
    inverter_rear_override_w_per_nm: float | None = _f("W/(N m)", "rear k_i per motor "
                                                       "instead of the rule", default=None,
                                                       ge=0.0)

    sources: dict[str, str] = Field(default_factory=dict, description="field → where its "
                                    "value came from (EPA, FASTSim, rule_…, paper, override)")

    @model_validator(mode="after")
    def _drive_fits(self) -> VehicleSpec:
        if self.motor_power_front_w + self.motor_power_rear_w <= 0.0:
            raise ValueError(f"{self.name}: some motor power is needed")
        if self.motor_power_front_w == 0.0 and self.rear_share != 1.0:
            raise ValueError(f"{self.name}: rear_share must be 1 with no front motor")
        if self.motor_power_rear_w == 0.0 and self.rear_share != 0.0:
            raise ValueError(f"{self.name}: rear_share must be 0 with no rear motor")
        return self

    def with_overrides(self, overrides: dict[str, Any]) -> VehicleSpec:
        """A validated copy with fields replaced; :attr:`sources` says ``override``."""
        unknown = [k for k in overrides if k not in type(self).model_fields]
        if unknown:
            known = list(type(self).model_fields)
            close = difflib.get_close_matches(unknown[0], known, n=1)
            hint = f" — did you mean {close[0]}?" if close else ""
            raise ValueError(f"{self.name}: unknown field {unknown[0]}{hint}")
        sources = {**self.sources, **{k: "override" for k in overrides}}
        return VehicleSpec.model_validate({**self.model_dump(), **overrides,
                                           "sources": sources})

    @property
    def measured(self) -> dict[str, float | None]:
        """Measured energy from the wall per cycle [kWh/100 km]."""
        return {"udds": self.udds_kwh_per_100km, "hwfet": self.hwfet_kwh_per_100km}

    def gear_ratio(self, axle: str) -> float:
        """Reduction ratio of ``axle`` (``front``/``rear``) [–]."""
        override = getattr(self, f"gear_ratio_{axle}_override")
        if override is not None:
            return override
        return rule_gear_ratio(self.wheel_radius_m, self.top_speed_kmh,
                               self.motor_max_speed_rpm)

    def motor(self, axle: str) -> MotorModel | None:
        """The motor model of one motor of ``axle``, or None if it has no motor."""
        power = getattr(self, f"motor_power_{axle}_w") / getattr(self, f"motors_{axle}")
        if power <= 0.0:
            return None
        w_max = rpm_to_rad_s(self.motor_max_speed_rpm)
        w_base = w_max / self.field_weakening_ratio
        t_max = getattr(self, f"max_torque_{axle}_override_nm") or power / w_base
        copper = getattr(self, f"copper_{axle}_override_nm2")
        if copper is None:
            copper = self.loss_scale * self.copper_loss_fraction * power / t_max**2
        inverter = getattr(self, f"inverter_{axle}_override_w_per_nm")
        if inverter is None:
            inverter = self.loss_scale * self.inverter_loss_fraction * power / t_max
        return MotorModel(max_torque_nm=t_max, max_power_w=power, max_speed_rad_s=w_max,
                          copper_nm2=copper, inverter_w_per_nm=inverter,
                          iron_w_s=self.loss_scale * self.iron_loss_fraction * power / w_base,
                          iron_w_s2=self.loss_scale * self.windage_loss_fraction * power
                          / w_base**2)

    def powertrain(self) -> PowertrainVehicle:
        """The description :func:`recs_model.physics.powertrain.simulate_powertrain`
        drives."""
        axles = {}
        for axle in ("front", "rear"):
            motor = self.motor(axle)
            axles[axle] = None if motor is None else AxleDrive(
                motor=motor, motors=getattr(self, f"motors_{axle}"),
                ratio=self.gear_ratio(axle), gear_efficiency=self.gear_efficiency)
        battery = BatteryModel(voc_v=self.battery_voc_v,
                               resistance_ohm=self.battery_resistance_ohm,
                               usable_kwh=self.battery_usable_kwh,
                               charge_limit_w=self.battery_charge_limit_w,
                               discharge_limit_w=self.battery_discharge_limit_w,
                               initial_soc=self.initial_soc)
        return PowertrainVehicle(
            name=self.name, a_n=self.a_n, b_n_per_mps=self.b_n_per_mps,
            c_n_per_mps2=self.c_n_per_mps2, mass_kg=self.test_mass_kg,
            inertia_mass_kg=self.inertia_mass_kg, wheel_radius_m=self.wheel_radius_m,
            front=axles["front"], rear=axles["rear"], rear_share=self.rear_share,
            battery=battery, aux_w=self.aux_w, charger_efficiency=self.charger_efficiency)

    def summary(self) -> dict[str, Any]:
        """The fields a listing shows (``recs vehicles``)."""
        return {"name": self.name, "make": self.make, "drive": self.drive,
                "test_vehicle_id": self.test_vehicle_id, "test_mass_kg": self.test_mass_kg,
                "a_n": self.a_n, "b_n_per_mps": self.b_n_per_mps,
                "c_n_per_mps2": self.c_n_per_mps2,
                "motor_power_kw": (self.motor_power_front_w + self.motor_power_rear_w) / 1e3,
                "udds_kwh_per_100km": self.udds_kwh_per_100km,
                "hwfet_kwh_per_100km": self.hwfet_kwh_per_100km,
                "data_flag": self.data_flag, "fastsim_name": self.fastsim_name}


# --------------------------------------------------------------------------------------
# building the library


INVERTER_EQUIVALENT_V = 5.0
"""Voltage drop of the closed loop's equivalent inverter [V]: with k_v = V/Kt the
inverter's loss per N m, only the products R/Kt² and V/Kt enter its energies, so one
voltage serves every axle and the torque constants follow (see :func:`vehicle_parameters`)."""

_ABSENT_MOTOR = {"resistance_ohm": 1.0, "torque_constant_nm_per_a": 1.0,
                 "rated_torque_nm": 1e-6, "max_torque_nm": 1e-6, "rated_power_w": 1e-6,
                 "max_power_w": 1e-6, "rated_speed_rpm": 1000.0, "max_speed_rpm": 20000.0}
"""The closed loop's stand-in for an axle without a motor: no torque (k then puts the
whole force on the driven axle, and the other axle brakes by friction)."""


def _wheel_motor(spec: VehicleSpec, axle: str) -> dict[str, float]:
    """The per-wheel motor of the closed loop equivalent to ``axle``'s drive.

    With n motors on the axle (1 central behind a differential, 2 at the wheels), ratio
    i and one wheel's torque T_w: T_m = 2 T_w / (n i), so per wheel the envelope is
    T_m,max n i / 2 and P_m,max n / 2, the top speed ω_m,max / i, the copper coefficient
    c_w = 2 c_m / (n i²) (n c_m T_m² = 2 c_w T_w²) and the inverter loss per N m
    k_w = k_m / i. The reduction's efficiency has no term in the closed loop (its
    energies leave it out; the powertrain model counts it).
    """
    motor = spec.motor(axle)
    if motor is None:
        return dict(_ABSENT_MOTOR)
    n = getattr(spec, f"motors_{axle}")
    i = spec.gear_ratio(axle)
    t_max = motor.max_torque_nm * n * i / 2.0
    p_max = motor.max_power_w * n / 2.0
    copper = 2.0 * motor.copper_nm2 / (n * i * i)
    k_w = motor.inverter_w_per_nm / i
    kt = INVERTER_EQUIVALENT_V / k_w if k_w > 0.0 else 1.0
    top_rpm = motor.max_speed_rad_s / i * 60.0 / (2.0 * math.pi)
    return {"resistance_ohm": copper * kt * kt, "torque_constant_nm_per_a": kt,
            "rated_torque_nm": t_max, "max_torque_nm": t_max, "rated_power_w": p_max,
            "max_power_w": p_max, "rated_speed_rpm": p_max / t_max * 60.0 / (2.0 * math.pi),
            "max_speed_rpm": top_rpm}


def vehicle_parameters(spec: VehicleSpec) -> Parameters:
    """The closed loop's :class:`~recs_model.params.Parameters` of a library car.

    The paper's car gives ``Parameters()`` itself (Tables III–V). Any other car: its
    road load as EPA's coefficients (``road.model = "coefficients"``, A, B, C), the test
    weight as the inertia of the whole car, four wheels of :func:`rule_wheel_inertia_kgm2`,
    static loads by :func:`rule_front_load_share`, its CG height with load transfer on,
    each axle's drive as the per-wheel motor of :func:`_wheel_motor` (inverter loss on;
    iron loss as the two axles' mean where a rule gives one), ``max_return`` blending,
    and the baseline k its rear share (fixed on a two-wheel-drive car), its battery and
    auxiliary load in the loop (``battery.in_loop``: charge and discharge limits, loss).
    What the closed loop does not model — the charger and the reduction's efficiency —
    the cycle's powertrain figures count (``recs cycle --vehicle``).

    Raises
    ------
    ValueError
        One line, naming the field, where a car's equivalent lies outside a parameter's
        range.
    """
    if spec.name == PAPER_VEHICLE_NAME and "override" not in spec.sources.values():
        return Parameters()
    j = rule_wheel_inertia_kgm2()
    r = spec.wheel_radius_m
    front_share = rule_front_load_share()
    wheelbase = spec.wheelbase_m
    motors = {axle: _wheel_motor(spec, axle) for axle in ("front", "rear")}
    # iron loss per wheel: n k_h ω_m + n k_e ω_m² on the axle, ω_m = i ω_w, so
    # (n/2) k_h i and (n/2) k_e i² per wheel; the closed loop has one pair for the four
    # wheels: the driven axles' mean (exact where they are alike, as on the library's cars)
    iron = []
    for axle in ("front", "rear"):
        motor, n, i = spec.motor(axle), getattr(spec, f"motors_{axle}"), spec.gear_ratio(axle)
        if motor is not None:
            iron.append((0.5 * n * motor.iron_w_s * i, 0.5 * n * motor.iron_w_s2 * i * i))
    k_h = sum(h for h, _ in iron) / len(iron)
    k_e = sum(e for _, e in iron) / len(iron)
    data = {
        "vehicle": {"mass_kg": spec.inertia_mass_kg - 4.0 * j / r**2, "wheelbase_m": wheelbase,
                    "lf_m": wheelbase * (1.0 - front_share), "lr_m": wheelbase * front_share,
                    "cg_height_m": spec.cg_height_m, "load_transfer": True,
                    "wheel_inertia_front_kgm2": j, "wheel_inertia_rear_kgm2": j,
                    "wheel_radius_m": r},
        "motors": motors,
        "road": {"model": "coefficients", "a_n": spec.a_n, "b_n_per_mps": spec.b_n_per_mps,
                 "c_n_per_mps2": spec.c_n_per_mps2},
        "braking": {"blending": "max_return"},
        "battery": {"in_loop": True, "voc_v": spec.battery_voc_v,
                    "resistance_ohm": spec.battery_resistance_ohm,
                    "usable_kwh": spec.battery_usable_kwh,
                    "charge_limit_w": spec.battery_charge_limit_w,
                    "discharge_limit_w": spec.battery_discharge_limit_w,
                    "initial_soc": spec.initial_soc, "aux_w": spec.aux_w,
                    "charger_efficiency": spec.charger_efficiency},
        "drivetrain": {"driven_axles": ("front" if spec.motor("rear") is None else
                                        "rear" if spec.motor("front") is None else "both")},
        "losses": {"inverter": True, "inverter_drop_v": INVERTER_EQUIVALENT_V,
                   "switching_coefficient": 0.0, "inverter_resistance_ohm": 0.0,
                   "iron": k_h > 0.0 or k_e > 0.0, "iron_hysteresis_w_s": k_h,
                   "iron_eddy_w_s2": k_e},
        "scenario": {"k_baseline": spec.rear_share},
    }
    from .params import describe_validation_error

    try:
        return Parameters.model_validate(data)
    except ValueError as err:
        raise ValueError(f"vehicle {spec.name!r}: {describe_validation_error(err)}") from None


def with_powertrain(result: CycleResult, spec: VehicleSpec | None = None) -> CycleResult:
    """``result`` with each strategy also driven through a car's whole powertrain.

    Each strategy's trace (the cycle; the optimal strategy its re-timed speed
    ``v_optimal_mps``) and k go through
    :func:`~recs_model.physics.powertrain.simulate_powertrain` with the parameters'
    blending and grade (and the trace's grade column): wheel energies, the motors' and
    the reduction's losses, auxiliaries, battery, friction, energy from the wall and the
    SOC (:attr:`~recs_model.cycles.CycleResult.powertrain`).

    Parameters
    ----------
    result : CycleResult
    spec : VehicleSpec, optional
        The car; default the paper's (:func:`paper_vehicle` of ``result.params``), whose
        SOC is only given where ``result.battery_usable_kwh`` is set.
    """
    import dataclasses

    import numpy as np

    from .cycles import DriveCycle
    from .physics.powertrain import simulate_powertrain

    paper = spec is None
    if spec is None:
        spec = paper_vehicle(result.params)
    if result.battery_usable_kwh is not None:
        spec = spec.with_overrides({"battery_usable_kwh": result.battery_usable_kwh})
    params = result.params
    totals = {}
    series = {}
    for strategy in result.strategies:
        trace = result.cycle
        if strategy.spec.optimise_phases:
            grade = trace.grade_percent
            trace = DriveCycle(name=trace.name, time_s=result.time_s,
                               speed_mps=result.v_optimal_mps, source=trace.source,
                               grade_percent=None if grade is None else
                               np.interp(result.time_s, trace.time_s, grade))
        car = spec if strategy.k == spec.rear_share else spec.with_overrides(
            {"rear_share": strategy.k})
        profile = None if trace.grade_percent is None else trace.grade_percent / 100.0
        run = simulate_powertrain(car.powertrain(), trace,
                                  grade=params.road.grade_percent / 100.0,
                                  grade_profile=profile, blending=params.braking.blending)
        values: dict[str, float | None] = dict(run.totals())
        values["battery_kwh_per_100km"] = run.battery_kwh_per_100km
        if paper and result.battery_usable_kwh is None:
            values["soc_end"] = None
        totals[strategy.name] = values
        series[strategy.name] = {
            "time_s": run.time_s, "battery_power_w": run.battery_power_w,
            "soc": run.soc, "friction_power_w": run.friction_power_w,
            "motor_power_front_w": run.motor_power_w[0],
            "motor_power_rear_w": run.motor_power_w[1]}
    return dataclasses.replace(result, powertrain=totals, vehicle=spec.name,
                               powertrain_series=series)


def _num(text: str) -> float | None:
    return float(text) if text.strip() else None


def spec_from_epa_row(row: dict[str, str]) -> VehicleSpec:
    """The :class:`VehicleSpec` of one row of ``epa_2022.csv``, gaps filled by the rules."""
    mass = float(row["etw_kg"])
    joined = bool(row["fastsim_selection"])
    fs = {name: _num(row[f"fastsim_{name}"]) for name in
          ("mc_max_kw", "ess_max_kwh", "aux_kw", "wheel_radius_m")}
    src: dict[str, str] = {}

    def from_fastsim(field: str, key: str, rule: str) -> None:
        src[field] = f"FASTSim {key}" if fs[key] is not None else rule

    power = rule_motor_power_w(mass, fs["mc_max_kw"])
    from_fastsim("motor_power_front_w", "mc_max_kw", "rule_motor_power_w, rule_power_split")
    src["motor_power_rear_w"] = src["motor_power_front_w"]
    share_f, share_r = rule_power_split(row["drive"])
    usable = rule_battery_kwh(mass, fs["ess_max_kwh"])
    from_fastsim("battery_usable_kwh", "ess_max_kwh", "rule_battery_kwh")
    voc = rule_battery_voltage_v()
    f_inv, f_cu = rule_loss_fractions()
    src.update({name: "EPA" for name in ("a_n", "b_n_per_mps", "c_n_per_mps2", "test_mass_kg",
                                         "inertia_mass_kg", "drive", "udds_kwh_per_100km",
                                         "hwfet_kwh_per_100km")})
    from_fastsim("wheel_radius_m", "wheel_radius_m", "rule_wheel_radius_m")
    from_fastsim("aux_w", "aux_kw", "rule_aux_w")
    src.update({
        "wheelbase_m": "rule_wheelbase_m", "cg_height_m": "rule_cg_height_m",
        "top_speed_kmh": "rule_top_speed_kmh", "motor_max_speed_rpm": "rule_motor_max_speed_rpm",
        "field_weakening_ratio": "rule_field_weakening_ratio", "rear_share": "rule_rear_share",
        "gear_efficiency": "rule_gear_efficiency",
        "inverter_loss_fraction": "rule_loss_fractions",
        "copper_loss_fraction": "rule_loss_fractions",
        "battery_voc_v": "rule_battery_voltage_v",
        "battery_resistance_ohm": "rule_battery_resistance_ohm",
        "battery_charge_limit_w": "rule_battery_power_w",
        "battery_discharge_limit_w": "rule_battery_power_w",
        "charger_efficiency": "rule_charger_efficiency"})
    return VehicleSpec(
        name=row["name"], make=row["make"], model=row["model"],
        test_vehicle_id=row["test_vehicle_id"], vehicle_type=row["vehicle_type"],
        drive=row["drive"], a_n=float(row["a_n"]), b_n_per_mps=float(row["b_n_per_mps"]),
        c_n_per_mps2=float(row["c_n_per_mps2"]), test_mass_kg=mass, inertia_mass_kg=mass,
        udds_kwh_per_100km=_num(row["udds_kwh_per_100km"]),
        hwfet_kwh_per_100km=_num(row["hwfet_kwh_per_100km"]), data_flag=row["data_flag"],
        fastsim_name=row["fastsim_name"] if joined else "",
        wheel_radius_m=rule_wheel_radius_m(fs["wheel_radius_m"]),
        wheelbase_m=rule_wheelbase_m(), cg_height_m=rule_cg_height_m(),
        top_speed_kmh=rule_top_speed_kmh(), motor_max_speed_rpm=rule_motor_max_speed_rpm(),
        field_weakening_ratio=rule_field_weakening_ratio(),
        motor_power_front_w=share_f * power, motor_power_rear_w=share_r * power,
        rear_share=rule_rear_share(share_f * power, share_r * power),
        gear_efficiency=rule_gear_efficiency(), inverter_loss_fraction=f_inv,
        copper_loss_fraction=f_cu, battery_voc_v=voc,
        battery_resistance_ohm=rule_battery_resistance_ohm(voc, usable),
        battery_usable_kwh=usable, battery_charge_limit_w=rule_battery_power_w(power),
        battery_discharge_limit_w=rule_battery_power_w(power),
        aux_w=rule_aux_w(fs["aux_kw"]), charger_efficiency=rule_charger_efficiency(),
        sources=src)


PAPER_VEHICLE_NAME = "FPEV-2 Kanon (Harada & Fujimoto 2014)"


def paper_vehicle(params: Parameters | None = None) -> VehicleSpec:
    """The paper's experimental EV as a library entry (default :class:`Parameters`).

    Four in-wheel motors (two per axle, direct drive, ratio 1, no gear loss), each with
    the envelope of Table II and the copper-loss coefficient c = R/Kt² of
    :attr:`recs_model.params.Motor.loss_coefficient` (no inverter loss, as in the
    paper); road load FDR = μ0 M g + b V (eq. 13, no aerodynamic term); inertia
    M + 2 (Jωf + Jωr)/r²; k = ``scenario.k_baseline``. The battery (160 V, boosted in
    the car) and the rest follow the rules; there is no measured figure.
    """
    p = Parameters() if params is None else params
    veh, front, rear = p.vehicle, p.motors.front, p.motors.rear
    usable = rule_battery_kwh(veh.mass_kg, None)
    voc = 160.0
    top_rpm = min(front.max_speed_rpm, rear.max_speed_rpm)
    power = 2.0 * (front.max_power_w + rear.max_power_w)
    src = {"a_n": "paper eq. 13", "b_n_per_mps": "paper eq. 13", "test_mass_kg": "paper",
           "inertia_mass_kg": "paper eq. 9", "motor_power_front_w": "paper Table II",
           "motor_power_rear_w": "paper Table II", "copper_front_override_nm2": "params",
           "copper_rear_override_nm2": "params", "rear_share": "scenario.k_baseline",
           "battery_voc_v": "paper (160 V)"}
    return VehicleSpec(
        name=PAPER_VEHICLE_NAME, make="Univ. Tokyo", model="FPEV-2 Kanon", drive="AWD",
        vehicle_type="Car", a_n=p.rolling_force_n, b_n_per_mps=p.viscous_n_s_per_m,
        c_n_per_mps2=p.quadratic_n_s2_per_m2, test_mass_kg=veh.mass_kg,
        inertia_mass_kg=veh.equivalent_mass_kg,
        wheel_radius_m=veh.wheel_radius_m, wheelbase_m=veh.wheelbase_m,
        cg_height_m=veh.cg_height_m,
        top_speed_kmh=rpm_to_rad_s(top_rpm) * veh.wheel_radius_m * KMH_PER_MPS,
        motor_max_speed_rpm=top_rpm, field_weakening_ratio=1.0,
        motor_power_front_w=2.0 * front.max_power_w, motor_power_rear_w=2.0 * rear.max_power_w,
        motors_front=2, motors_rear=2, rear_share=p.scenario.k_baseline, gear_efficiency=1.0,
        inverter_loss_fraction=0.0, copper_loss_fraction=0.0,
        battery_voc_v=voc, battery_resistance_ohm=rule_battery_resistance_ohm(voc, usable),
        battery_usable_kwh=usable, battery_charge_limit_w=rule_battery_power_w(power),
        battery_discharge_limit_w=rule_battery_power_w(power), aux_w=0.0,
        charger_efficiency=1.0, gear_ratio_front_override=1.0, gear_ratio_rear_override=1.0,
        max_torque_front_override_nm=front.max_torque_nm,
        max_torque_rear_override_nm=rear.max_torque_nm,
        copper_front_override_nm2=front.loss_coefficient,
        copper_rear_override_nm2=rear.loss_coefficient, sources=src)


@lru_cache(maxsize=1)
def epa_vehicles() -> tuple[VehicleSpec, ...]:
    """The 91 EPA 2022 test vehicles of ``assets/vehicles/epa_2022.csv``, in its order."""
    text = resources.files("assets").joinpath("vehicles", "epa_2022.csv").read_text(
        encoding="utf-8")
    return tuple(spec_from_epa_row(row) for row in csv.DictReader(io.StringIO(text)))


def library() -> tuple[VehicleSpec, ...]:
    """Every vehicle: the EPA test vehicles, then the paper's car."""
    return (*epa_vehicles(), paper_vehicle())


def search_vehicles(text: str | None = None) -> list[VehicleSpec]:
    """The library's vehicles whose name contains ``text`` (case-insensitive; all for
    None or empty)."""
    if not text:
        return list(library())
    key = text.casefold()
    return [v for v in library() if key in v.name.casefold()]


def _closest_name(key: str, names: list[str], cutoff: float = 0.7) -> str | None:
    """The name with the part most like ``key`` (a misspelt part of a name, as people
    type them: "mdoel 3 rwd"), if that part is at least ``cutoff`` alike."""
    best, best_ratio = None, cutoff
    width = len(key)
    for name in names:
        low = name.casefold()
        for start in range(max(len(low) - width, 0) + 1):
            ratio = difflib.SequenceMatcher(None, key, low[start:start + width]).ratio()
            if ratio > best_ratio:
                best, best_ratio = name, ratio
    return best


def find_vehicle(name: str) -> VehicleSpec:
    """The vehicle named ``name``: an exact match (case-insensitive), else the only one
    whose name contains it.

    Raises
    ------
    ValueError
        One line: no match (with a did-you-mean) or several (naming a few).
    """
    key = name.strip().casefold()
    everything = library()
    for spec in everything:
        if spec.name.casefold() == key:
            return spec
    hits = [v for v in everything if key and key in v.name.casefold()]
    if len(hits) == 1:
        return hits[0]
    names = [v.name for v in everything]
    if not hits:
        close = _closest_name(key, names)
        hint = f" — did you mean {close!r}?" if close else ""
        raise ValueError(f"vehicle {name!r}: no such vehicle{hint} (recs vehicles --search "
                         "TEXT lists them)")
    shown = ", ".join(repr(v.name) for v in hits[:3])
    more = f" and {len(hits) - 3} more" if len(hits) > 3 else ""
    raise ValueError(f"vehicle {name!r}: {len(hits)} vehicles match ({shown}{more}); give "
                     "more of the name")


__all__ = [
    "KWH_PER_GALLON_EQUIVALENT",
    "PAPER_VEHICLE_NAME",
    "VehicleSpec",
    "epa_vehicles",
    "find_vehicle",
    "kwh_per_100km_to_kwh_per_100mi",
    "kwh_per_100km_to_mpge",
    "kwh_per_100mi_to_kwh_per_100km",
    "library",
    "mpge_to_kwh_per_100km",
    "paper_vehicle",
    "search_vehicles",
    "spec_from_epa_row",
    "vehicle_parameters",
    "with_powertrain",
]

