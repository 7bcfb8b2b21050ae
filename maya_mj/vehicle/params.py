"""Vehicle parameter sets: the typed form of ``maya_mj/conf/vehicle/*.yaml``.

The YAML files are the single source of a vehicle's numbers. The MJCF body
(:mod:`maya_mj.vehicle.mjcf`) and the force kernel (:mod:`maya_mj.vehicle.dynamics`) are
both derived from a :class:`VehicleParams`, so geometry and physics cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from maya_mj.paths import CONF_DIR
from maya_mj.vehicle.dynamics import MIN_FRICTION_SCALE

VEHICLE_TYPES = ("car", "suv", "truck")
BODY_STYLES = ("sedan", "suv", "box_truck")
TIRE_MODELS = ("magic_formula", "unity")
# How a vehicle is simulated: our slip model (a rigid body on ray suspensions, whose tyre,
# suspension and powertrain forces the kernels compute), or the multibody vehicle of stock
# MuJoCo (maya_mj.vehicle.multibody), on the test track.
VEHICLE_MODELS = ("slip", "mjcf")

SHIFT_HYSTERESIS = 1.15  # an upshift's landing rpm over the downshift rpm, at least


@dataclass
class ChassisParams:
    length: float
    width: float
    height: float
    mass: float
    inertia: list[float]
    com_height: float
    drag_area: float
    style: str = "sedan"


@dataclass
class GeometryParams:
    wheelbase: float
    front_axle: float
    track_front: float
    track_rear: float


@dataclass
class WheelParams:
    radius: float
    width: float
    mass: float


@dataclass
class SuspensionParams:
    travel: float
    stiffness: float
    damping: float
    bump_stop_stiffness: float
    bump_stop_damping: float
    # Anti-roll bars: the roll stiffness (N·m/rad) each axle adds to its springs'. Their
    # split sets how the lateral load transfer divides between the axles, and with
    # load-sensitive tyres the more an axle carries, the sooner it lets go.
    roll_stiffness_front: float = 0.0
    roll_stiffness_rear: float = 0.0
    # Roll-centre heights above the road (m): the links carry the share h_rc / h_cg of an
    # axle's lateral load transfer straight to its outside wheel, and the body rolls only
    # under the rest.
    roll_centre_front: float = 0.0
    roll_centre_rear: float = 0.0


@dataclass
class FrictionCurve:
    """Unity-style slip curve: rises to (extremum_slip, extremum_value), falls to the asymptote."""

    extremum_slip: float
    extremum_value: float
    asymptote_slip: float
    asymptote_value: float


@dataclass
class MagicFormula:
    """One axle's tyres as Pacejka's Magic Formula: pure slip ``D sin(C atan(B x - E (B x -
    atan(B x))))`` in the slip ratio and in tan(slip angle), as MF-Tyre/PAC2002 writes it,
    with the coefficient names of the ADAMS handbook that CommonRoad's multi-body model
    uses. Camber, turn slip and the curves' shifts are left out: our wheels stand upright.

    The defaults are a generic passenger-car tyre; the vehicle files set their own.
    """

    nominal_load: float = 4000.0  # Fz0, N
    p_cx1: float = 1.65  # shape factor of the longitudinal curve
    p_dx1: float = 1.15  # friction μx at Fz0
    p_dx2: float = -0.08  # μx's change with load: μx = p_dx1 (1 + p_dx2 dfz), dfz = Fz/Fz0 - 1
    p_ex1: float = 0.3  # curvature of the longitudinal curve past its peak (<= 0.9)
    p_kx1: float = 22.0  # longitudinal slip stiffness over the load, Kx/Fz
    p_cy1: float = 1.3  # shape factor of the lateral curve: it keeps sin(C pi/2) of its peak
    p_dy1: float = 1.0  # friction μy at Fz0
    p_dy2: float = -0.1  # μy's change with load
    p_ey1: float = -0.5  # curvature of the lateral curve (<= 0.9)
    # Cornering stiffness Ky = p_ky1 Fz0 sin(2 atan(Fz / (p_ky2 Fz0))): it grows with the
    # load more slowly than the load, and peaks at p_ky2 Fz0.
    p_ky1: float = 18.0
    p_ky2: float = 2.0
    # Combined slip: Fx is weighted by cos(atan(Bxa tan a)), Bxa = r_bx1 cos(atan(r_bx2 κ)),
    # and Fy by cos(atan(Byk κ)), Byk = r_by1 cos(atan(r_by2 tan a)): a tyre that brakes
    # hard corners less, and one that corners hard brakes less.
    r_bx1: float = 13.0
    r_bx2: float = 10.0
    r_by1: float = 7.0
    r_by2: float = 9.0
    # Aligning torque -t Fy, the pneumatic trail t = trail cos(2 atan(tan a / trail_slip)):
    # it pulls the lateral force behind the contact patch, and past trail_slip ahead of it.
    trail: float = 0.03  # m, at zero slip
    trail_slip: float = 0.12

    def cornering_stiffness(self, load: float) -> float:
        """N per unit of tan(slip angle) at ``load``: p_ky1 Fz0 sin(2 atan(q)), q = Fz /
        (p_ky2 Fz0), as 2 q / (1 + q²) (the force kernel's formula, on arrays there)."""
        q = load / (self.p_ky2 * self.nominal_load)
        return self.p_ky1 * self.nominal_load * 2.0 * q / (1.0 + q * q)

    def friction(self, load: float) -> tuple[float, float]:
        """(μx, μy) at ``load``: p_d1 (1 + p_d2 dfz), floored as the force kernel does."""
        dfz = load / self.nominal_load - 1.0
        return (
            self.p_dx1 * max(1.0 + self.p_dx2 * dfz, MIN_FRICTION_SCALE),
            self.p_dy1 * max(1.0 + self.p_dy2 * dfz, MIN_FRICTION_SCALE),
        )


@dataclass
class TireParams:
    """The tyres: slip relaxation, carcass damping and rolling resistance, and the force
    curves of ``model``: ``magic_formula`` (per axle, ``front`` and ``rear``) or ``unity``,
    the paper's WheelCollider curves (``forward``, ``sideways``, ``load_sensitivity``, the
    same on every wheel)."""

    forward: FrictionCurve
    sideways: FrictionCurve
    relaxation_length: float
    deflection_damping: float
    rolling_resistance: float
    load_sensitivity: float
    model: str = "magic_formula"
    front: MagicFormula = field(default_factory=MagicFormula)
    rear: MagicFormula = field(default_factory=MagicFormula)


@dataclass
class PowertrainParams:
    peak_torque: float
    # (rpm, fraction of peak) pairs; typed loosely because OmegaConf rejects ints in nested
    # float lists, and checked in _validate.
    torque_curve: list[Any]
    idle_rpm: float
    redline_rpm: float
    launch_rpm: float
    gear_ratios: list[float]
    reverse_ratio: float
    final_drive: float
    efficiency: float
    upshift_rpm: list[float]
    downshift_rpm: list[float]
    shift_time: float
    drive_split: float
    engine_brake_torque: float
    max_speed: float


@dataclass
class BrakeParams:
    brake_torque: float
    rear_brake_ratio: float
    handbrake_torque: float


@dataclass
class SteeringParams:
    max_angle: float
    max_rate: float
    ratio: float = 16.0  # steering-wheel angle over road-wheel angle (FMVSS 126's angles)
    # The steering's give at each front wheel: rad of road-wheel angle per N·m about the
    # kingpin, where the lateral force acts behind it by the tyre's pneumatic trail and the
    # caster trail (m).
    compliance: float = 0.0
    caster_trail: float = 0.0
    # s: the road wheels' lag behind the steering (the elasticity and damping of the
    # column, the rack and the tyre's twist between them)
    lag: float = 0.03


@dataclass
class VehicleParams:
    name: str
    chassis: ChassisParams
    geometry: GeometryParams
    wheels: WheelParams
    suspension: SuspensionParams
    tire: TireParams
    powertrain: PowertrainParams
    brakes: BrakeParams
    steering: SteeringParams
    model: str = "slip"  # one of VEHICLE_MODELS

    @property
    def wheel_spin_inertia(self) -> float:
        """Spin inertia of one wheel, kg·m², as Unity's WheelCollider takes it (a disc)."""
        return 0.5 * self.wheels.mass * self.wheels.radius**2

    @property
    def rest_ride_height(self) -> float:
        """Static sag of the springs under the vehicle's weight, shared evenly by the corners."""
        load = self.chassis.mass * 9.81 / 4.0
        return load / self.suspension.stiffness

    def static_wheel_loads(self) -> tuple[float, float]:
        """N on one front and on one rear wheel at rest, from where the centre of mass lies."""
        g = self.geometry
        weight = self.chassis.mass * 9.81
        front = 0.5 * weight * (g.wheelbase - g.front_axle) / g.wheelbase
        return front, 0.5 * weight - front

    def linear_understeer(self) -> float:
        """The understeer gradient (rad of road-wheel angle per m/s² of lateral acceleration)
        that the linear bicycle model gives: each axle's load over its cornering stiffness
        at rest, and the steering's compliance under the front's share. Load transfer and
        roll add to what the test track measures (``steady_circle``); the path-following
        controller feeds this forward, as a driver who knows the car."""
        front, rear = self.static_wheel_loads()
        t = self.tire

        def cornering(load: float, mf: MagicFormula) -> float:
            if t.model == "unity":
                return 1.5 * t.sideways.extremum_value / t.sideways.extremum_slip * load
            return mf.cornering_stiffness(load)

        trail = t.front.trail if t.model == "magic_formula" else 0.0
        s = self.steering
        slip = front / cornering(front, t.front) - rear / cornering(rear, t.rear)
        compliance = s.compliance * (trail + s.caster_trail) * front
        return (slip + compliance) / 9.81

    def wheel_mounts(self) -> list[tuple[float, float]]:
        """(x, y) of the four wheel centres in the chassis frame: FL, FR, RL, RR."""
        g = self.geometry
        rear = g.front_axle - g.wheelbase
        return [
            (g.front_axle, g.track_front / 2),
            (g.front_axle, -g.track_front / 2),
            (rear, g.track_rear / 2),
            (rear, -g.track_rear / 2),
        ]

    def drive_shares(self) -> list[float]:
        """Share of the gearbox output torque at each wheel (FL, FR, RL, RR): open diffs."""
        front = self.powertrain.drive_split / 2
        rear = (1 - self.powertrain.drive_split) / 2
        return [front, front, rear, rear]

    def suspension_top(self) -> float:
        """Height of the suspension's top (wheel centre at full bump) above the centre of mass.

        Chosen so that at the static sag the wheel centre sits one radius above the road
        while the centre of mass sits at ``chassis.com_height``.
        """
        s = self.suspension
        return self.wheels.radius + s.travel - self.rest_ride_height - self.chassis.com_height


@dataclass
class DrivingConditions:
    """Road and driver-aid settings shared by every vehicle, with the paper's option names."""

    traction: float = 0.5
    forward_slip_limit: float = 0.1
    sideway_slip_limit: float = 0.1
    # `traction` scales grip relative to this value, the paper's default, which the tire
    # curves above are calibrated to (dry asphalt).
    nominal_traction: float = 0.5
    # Anti-lock brakes hold braking wheels at forward_slip_limit; the hand brake still locks.
    anti_lock_brakes: bool = True
    air_density: float = 1.225

    def __post_init__(self) -> None:
        _require(0.0 < self.traction <= 1.0, "traction", self.traction, "must be in (0, 1]")
        for key in ("forward_slip_limit", "sideway_slip_limit"):
            value = getattr(self, key)
            _require(0.0 < value < 1.0, key, value, "must be in (0, 1)")

    @property
    def grip_scale(self) -> float:
        return self.traction / self.nominal_traction


class VehicleConfigError(ValueError):
    """A vehicle parameter file or value is invalid; the message names file, field and value."""


def _require(ok: bool, key: str, value: object, why: str, source: str = "") -> None:
    if not ok:
        where = f"{source}: " if source else ""
        raise VehicleConfigError(f"{where}{key}={value!r} {why}")


def vehicle_params(cfg: DictConfig | dict, source: str = "<config>") -> VehicleParams:
    """Build and validate :class:`VehicleParams` from a config node.

    Unknown or missing keys and wrong types are reported with ``source`` and the key.
    """
    try:
        merged = OmegaConf.merge(OmegaConf.structured(VehicleParams), cfg)
        params: VehicleParams = OmegaConf.to_object(merged)  # type: ignore[assignment]
    except OmegaConfBaseException as err:
        raise VehicleConfigError(f"{source}: {err.msg if hasattr(err, 'msg') else err}") from err
    _validate(params, source)
    return params


def load_vehicle(name_or_path: str | Path) -> VehicleParams:
    """Load a vehicle type by name (``car``, ``suv``, ``truck``) or from a YAML file."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = CONF_DIR / "vehicle" / f"{name_or_path}.yaml"
        if not path.is_file():
            known = ", ".join(VEHICLE_TYPES)
            raise VehicleConfigError(f"unknown vehicle type {str(name_or_path)!r}; known: {known}")
    if not path.is_file():
        raise VehicleConfigError(f"{path}: no such vehicle file")
    return vehicle_params(OmegaConf.load(path), source=str(path))


def _validate(p: VehicleParams, source: str) -> None:
    def positive(key: str, value: float) -> None:
        _require(value > 0, key, value, "must be positive", source)

    c, g, w, s, t, pt = p.chassis, p.geometry, p.wheels, p.suspension, p.tire, p.powertrain
    for key in ("length", "width", "height", "mass", "com_height", "drag_area"):
        positive(f"chassis.{key}", getattr(c, key))
    _require(
        len(c.inertia) == 3 and min(c.inertia) > 0,
        "chassis.inertia",
        c.inertia,
        "must be three positive principal moments",
        source,
    )
    _require(
        c.style in BODY_STYLES, "chassis.style", c.style, f"must be one of {BODY_STYLES}", source
    )
    for key in ("wheelbase", "track_front", "track_rear"):
        positive(f"geometry.{key}", getattr(g, key))
    _require(
        0 < g.front_axle < g.wheelbase,
        "geometry.front_axle",
        g.front_axle,
        f"must lie between the axles (0, wheelbase={g.wheelbase})",
        source,
    )
    for key in ("radius", "width", "mass"):
        positive(f"wheels.{key}", getattr(w, key))
    for key in ("travel", "stiffness", "damping", "bump_stop_stiffness", "bump_stop_damping"):
        positive(f"suspension.{key}", getattr(s, key))
    _require(
        p.rest_ride_height < s.travel,
        "suspension.stiffness",
        s.stiffness,
        f"lets the static sag ({p.rest_ride_height:.3f} m) exceed the travel ({s.travel} m)",
        source,
    )
    for name in ("forward", "sideways"):
        curve: FrictionCurve = getattr(t, name)
        _require(
            0 < curve.extremum_slip < curve.asymptote_slip,
            f"tire.{name}.asymptote_slip",
            curve.asymptote_slip,
            "must exceed a positive extremum_slip",
            source,
        )
        _require(
            0 < curve.asymptote_value <= curve.extremum_value,
            f"tire.{name}.asymptote_value",
            curve.asymptote_value,
            "must be positive and at most extremum_value",
            source,
        )
    positive("tire.relaxation_length", t.relaxation_length)
    _require(t.model in TIRE_MODELS, "tire.model", t.model, f"must be one of {TIRE_MODELS}", source)
    _require(
        p.model in VEHICLE_MODELS, "model", p.model, f"must be one of {VEHICLE_MODELS}", source
    )
    for axle in ("front", "rear"):
        mf: MagicFormula = getattr(t, axle)
        for key in ("nominal_load", "p_cx1", "p_dx1", "p_kx1", "p_cy1", "p_dy1", "p_ky1", "p_ky2"):
            positive(f"tire.{axle}.{key}", getattr(mf, key))
        for key in ("p_ex1", "p_ey1"):
            # At 1 the curve folds back; past 0.9 it creeps to its asymptote so slowly that
            # the kernels' table (dynamics.TYRE_CURVE_POINTS) misses it by more than 1e-5.
            _require(getattr(mf, key) <= 0.9, f"tire.{axle}.{key}", getattr(mf, key),
                     "must be at most 0.9 (towards 1 the curve folds back)", source)  # fmt: skip
        for key in ("r_bx1", "r_by1", "trail", "trail_slip"):
            _require(getattr(mf, key) >= 0.0, f"tire.{axle}.{key}", getattr(mf, key),
                     "must not be negative", source)  # fmt: skip
        positive(f"tire.{axle}.trail_slip", mf.trail_slip)
    for key in ("roll_stiffness_front", "roll_stiffness_rear", "roll_centre_front",
                "roll_centre_rear"):  # fmt: skip
        _require(getattr(s, key) >= 0.0, f"suspension.{key}", getattr(s, key),
                 "must not be negative", source)  # fmt: skip
    _require(
        len(pt.gear_ratios) == 6,
        "powertrain.gear_ratios",
        pt.gear_ratios,
        "must list 6 forward gears",
        source,
    )
    ratios = pt.gear_ratios
    _require(
        all(a > b > 0 for a, b in zip(ratios, ratios[1:], strict=False)),
        "powertrain.gear_ratios",
        ratios,
        "must be positive and decreasing",
        source,
    )
    _require(
        pt.idle_rpm < pt.launch_rpm < pt.redline_rpm,
        "powertrain.launch_rpm",
        pt.launch_rpm,
        "must lie between idle_rpm and redline_rpm",
        source,
    )
    try:
        pt.torque_curve = [[float(rpm), float(fraction)] for rpm, fraction in pt.torque_curve]
    except (TypeError, ValueError):
        _require(
            False,
            "powertrain.torque_curve",
            pt.torque_curve,
            "must be a list of (rpm, fraction) pairs",
            source,
        )
    rpms = [point[0] for point in pt.torque_curve]
    _require(
        len(rpms) >= 2 and all(a < b for a, b in zip(rpms, rpms[1:], strict=False)),
        "powertrain.torque_curve",
        pt.torque_curve,
        "must be at least two (rpm, fraction) points in rising rpm",
        source,
    )
    _require(
        0 <= pt.drive_split <= 1,
        "powertrain.drive_split",
        pt.drive_split,
        "must be in [0, 1]",
        source,
    )
    # Hysteresis: after an upshift the engine must land well above the downshift speed, or
    # the gearbox would hunt between two gears: the torque gap of the shift itself costs
    # speed (a truck at 5 m/s lost 5 % in its 0.5 s and shifted back, again and again).
    step = max(a / b for a, b in zip(ratios, ratios[1:], strict=False))
    for i, which in enumerate(("zero", "full")):
        up, down = pt.upshift_rpm[i], pt.downshift_rpm[i]
        landing = up / step
        _require(
            landing >= SHIFT_HYSTERESIS * down,
            "powertrain.downshift_rpm",
            pt.downshift_rpm,
            f"at {which} throttle must be at most upshift/ratio step/{SHIFT_HYSTERESIS:g} "
            f"({landing / SHIFT_HYSTERESIS:.0f} rpm): the gearbox would hunt",
            source,
        )
    for key in ("brake_torque", "handbrake_torque"):
        positive(f"brakes.{key}", getattr(p.brakes, key))
    positive("steering.max_angle", p.steering.max_angle)
    positive("steering.max_rate", p.steering.max_rate)
    positive("steering.ratio", p.steering.ratio)
    for key in ("compliance", "caster_trail", "lag"):
        value = getattr(p.steering, key)
        _require(value >= 0.0, f"steering.{key}", value, "must not be negative", source)
    _require(
        p.suspension_top() > -c.com_height,
        "chassis.com_height",
        c.com_height,
        "puts the suspension mounts below the road",
        source,
    )


__all__ = [
    "VEHICLE_TYPES",
    "DrivingConditions",
    "FrictionCurve",
    "MagicFormula",
    "VehicleConfigError",
    "VehicleParams",
    "load_vehicle",
    "vehicle_params",
]
