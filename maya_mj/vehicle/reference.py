"""CommonRoad's multi-body vehicle model run with one of our vehicles' parameters: a
reference that no one here wrote, on the same manoeuvres as ours, for a side-by-side check.

The model (``commonroad-vehicle-models``, Althoff & Würsching, "CommonRoad: Vehicle
Models", 2020; the ``dev`` extra) is a sprung mass on two unsprung axles, with roll, pitch
and heave, springs and auxiliary roll stiffness per axle, roll axes and a Magic Formula tyre
in combined slip. :func:`multibody_parameters` gives it our mass, inertias, geometry,
springs, bars, roll centres and tyres. Its tyre takes one coefficient set for all four
wheels, with friction and cornering stiffness linear in the load; ours are per axle and
load-sensitive, so the adapter re-evaluates each wheel's coefficients at that wheel's load
and axle (:func:`our_tyres`). What it has no place for (the steering's compliance and lag,
the tyres' relaxation length) must be off on our side for a like-with-like comparison:
:func:`comparable` gives that variant of one of our vehicles.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Callable, Iterator
from types import SimpleNamespace

import numpy as np

from maya_mj.vehicle.handling import (
    CIRCLE_SPEED,
    CIRCLE_STEER_RATE,
    STEP_SPEED,
    STEP_WHEEL_RATE,
    circle_figures,
    step_figures,
)
from maya_mj.vehicle.params import MagicFormula, VehicleParams

STEP = 1e-3  # s, the classic Runge-Kutta step the model is integrated with
TYRE_VERTICAL_STIFFNESS = 158294.0  # N/m, CommonRoad's BMW 320i tyre (ours is rigid)


def comparable(p: VehicleParams) -> VehicleParams:
    """``p`` without what the reference cannot model: a rigid, instant steering and tyres
    without relaxation (1 mm) or carcass damping."""
    steering = dataclasses.replace(p.steering, compliance=0.0, lag=0.0)
    tire = dataclasses.replace(p.tire, relaxation_length=0.001, deflection_damping=0.0)
    return dataclasses.replace(p, steering=steering, tire=tire)


def multibody_parameters(p: VehicleParams):
    """CommonRoad's parameter set for the multi-body model, with our vehicle's numbers (its
    own BMW 320i where ours has none: the pin joint between body and axles, the unsprung
    roll inertias)."""
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    mb = parameters_vehicle2()
    g, c, s, w = p.geometry, p.chassis, p.suspension, p.wheels
    unsprung = 2.0 * w.mass  # an axle: our wheels carry their mass, the chassis the rest
    sprung = c.mass - 2.0 * unsprung
    # Their tyre deflects in series with the spring; ours is rigid, so the spring stiffens
    # to keep the wheel rate.
    spring = 1.0 / (1.0 / s.stiffness - 1.0 / TYRE_VERTICAL_STIFFNESS)
    brakes = p.brakes
    values = {
        "l": c.length,
        "w": c.width,
        "m": c.mass,
        "m_s": sprung,
        "m_uf": unsprung,
        "m_ur": unsprung,
        "a": g.front_axle,
        "b": g.wheelbase - g.front_axle,
        "I_Phi_s": c.inertia[0],
        "I_y_s": c.inertia[1],
        "I_z": c.inertia[2],
        "I_xz_s": 0.0,
        "K_sf": spring,
        "K_sr": spring,
        "K_sdf": s.damping,
        "K_sdr": s.damping,
        "T_f": g.track_front,
        "T_r": g.track_rear,
        # "Auxiliary torsion roll stiffness per axle (normally negative)": the bars.
        "K_tsf": -s.roll_stiffness_front,
        "K_tsr": -s.roll_stiffness_rear,
        "K_zt": TYRE_VERTICAL_STIFFNESS,
        "h_cg": c.com_height,
        "h_s": (c.mass * c.com_height - 2.0 * unsprung * w.radius) / sprung,
        "h_raf": s.roll_centre_front,
        "h_rar": s.roll_centre_rear,
        "I_y_w": p.wheel_spin_inertia,
        "K_lt": 0.0,
        "R_w": w.radius,
        "T_sb": 1.0 / (1.0 + brakes.rear_brake_ratio),
        "T_se": p.powertrain.drive_split,
        "D_f": 0.0,
        "D_r": 0.0,
        "E_f": 0.0,
        "E_r": 0.0,
    }
    for key, value in values.items():
        setattr(mb, key, float(value))
    mb.steering.max, mb.steering.min = p.steering.max_angle, -p.steering.max_angle
    mb.steering.v_max, mb.steering.v_min = p.steering.max_rate, -p.steering.max_rate
    tyre = mb.tire
    for field in dataclasses.fields(tyre):
        setattr(tyre, field.name, 0.0)  # shifts, camber terms and the κ-induced side force
    front = p.tire.front
    tyre.p_cx1, tyre.p_ex1, tyre.p_kx1 = front.p_cx1, front.p_ex1, front.p_kx1
    tyre.p_cy1, tyre.p_ey1 = front.p_cy1, front.p_ey1
    tyre.r_bx1, tyre.r_bx2, tyre.r_cx1 = front.r_bx1, front.r_bx2, 1.0
    tyre.r_by1, tyre.r_by2, tyre.r_cy1 = front.r_by1, front.r_by2, 1.0
    return mb


def _coefficients(mf: MagicFormula, load: float, base) -> SimpleNamespace:
    """The reference tyre's coefficients for one wheel at ``load``: ours, with the friction
    and cornering stiffness that our load dependence gives there."""
    out = SimpleNamespace(**vars(base))
    out.p_dx1, out.p_dy1 = mf.friction(load)
    out.p_ky1 = -mf.cornering_stiffness(load) / max(load, 1.0)  # CommonRoad's sign: negative
    out.p_kx1, out.p_cx1, out.p_ex1 = mf.p_kx1, mf.p_cx1, mf.p_ex1
    out.p_cy1, out.p_ey1 = mf.p_cy1, mf.p_ey1
    out.r_bx1, out.r_bx2, out.r_by1, out.r_by2 = mf.r_bx1, mf.r_bx2, mf.r_by1, mf.r_by2
    return out


@contextlib.contextmanager
def our_tyres(p: VehicleParams) -> Iterator[Callable[[], None]]:
    """While open, the reference's pure-slip tyre functions take each wheel's coefficients
    from our tyres at its load and axle. The model calls each function for the four wheels
    in the order FL, FR, RL, RR; the yielded ``check`` (after each evaluation) resets the
    count and refuses a model that calls them otherwise."""
    import vehiclemodels.utils.tire_model as tire_model

    calls = {"formula_longitudinal": 0, "formula_lateral": 0}
    originals = {name: getattr(tire_model, name) for name in calls}

    def wrap(name: str) -> Callable:
        def wrapped(slip, gamma, load, base):
            axle = p.tire.front if calls[name] < 2 else p.tire.rear
            calls[name] += 1
            return originals[name](slip, gamma, load, _coefficients(axle, load, base))

        return wrapped

    def check() -> None:
        if any(count != 4 for count in calls.values()):
            raise RuntimeError(
                f"CommonRoad's multi-body model called its tyre functions {calls} times in one "
                "evaluation, not 4 each: the per-axle adapter does not fit this version"
            )
        for name in calls:
            calls[name] = 0

    for name in calls:
        setattr(tire_model, name, wrap(name))
    try:
        yield check
    finally:
        for name, function in originals.items():
            setattr(tire_model, name, function)


def simulate(
    p: VehicleParams,
    speed: float,
    steer: Callable[[float], float],
    seconds: float,
    until: Callable[[np.ndarray], bool] | None = None,
) -> np.ndarray:
    """The reference with our vehicle ``p`` from ``speed`` straight ahead, its front wheels
    steered towards ``steer(t)`` (rad) at its rate limit and the speed held: rows of (t,
    steer angle, yaw rate, lateral acceleration v r, roll, sideslip) every step."""
    from vehiclemodels.init_mb import init_mb
    from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

    mb = multibody_parameters(p)
    x = np.asarray(init_mb([0.0, 0.0, 0.0, speed, 0.0, 0.0, 0.0], mb), dtype=float)
    rows = []
    with our_tyres(p) as check:

        def f(state: np.ndarray, u: list[float]) -> np.ndarray:
            rate = np.asarray(vehicle_dynamics_mb(list(state), u, mb), dtype=float)
            check()
            return rate

        for k in range(int(round(seconds / STEP))):
            t = k * STEP
            u = [(steer(t) - x[2]) / STEP, 2.0 * (speed - x[3])]
            k1 = f(x, u)
            k2 = f(x + 0.5 * STEP * k1, u)
            k3 = f(x + 0.5 * STEP * k2, u)
            k4 = f(x + STEP * k3, u)
            x = x + STEP / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            # The sprung mass's roll, to the right positive as ours (theirs is to the left).
            rows.append((t + STEP, x[2], x[5], x[3] * x[5], -x[6], math.atan2(x[10], x[3])))
            if until is not None and until(x):
                break
    return np.asarray(rows)


def step_steer(p: VehicleParams, angle: float, speed: float = STEP_SPEED) -> dict:
    """ISO 7401 on the reference: the front wheels turned to ``angle`` at our steering
    robot's rate, the figures by :func:`maya_mj.vehicle.handling.step_figures`."""
    rate = math.radians(STEP_WHEEL_RATE) / p.steering.ratio
    rows = simulate(p, speed, lambda t: min(rate * t, angle), 4.0)
    figures, _ = step_figures(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], angle)
    return figures


def steady_circle(p: VehicleParams, speed: float = CIRCLE_SPEED, up_to: float = 5.0) -> dict:
    """ISO 4138 on the reference, as :func:`maya_mj.vehicle.handling.steady_circle` runs it
    (the steering ramped at 0.25 °/s at constant speed), to ``up_to`` m/s²: the linear
    range that the gradients are fitted to, and a margin."""
    rate = math.radians(CIRCLE_STEER_RATE)
    rows = simulate(p, speed, lambda t: rate * t, 60.0, until=lambda x: x[3] * x[5] > up_to)
    return circle_figures(p, speed, rows[:, 3], rows[:, 1], rows[:, 4], rows[:, 5], None)
