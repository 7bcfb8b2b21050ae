"""Vehicle force model: suspension, slip-based tires, powertrain and brakes, as one pure step.

The physics is written as *element kernels*: pure functions of scalars for one vehicle
(:func:`vehicle_drive`: steering, gearbox, engine) and for one wheel of it
(:func:`wheel_step`: ray, suspension, tire, brakes, wheel spin). They take the whole
``(V, ...)`` arrays plus the element's indices ``v`` and ``w``, so that each backend maps
them its own way over the same source:

* the CPU backend (:mod:`maya_mj.vehicle.fleet`) compiles them on
  :mod:`maya_mj.vehicle.scalar_math` (numpy's names as scalar functions) with
  numba and loops over vehicles and wheels, writing into preallocated arrays: no array
  temporaries, so a step costs about half a microsecond per vehicle;
* the MJX backend uses :func:`make_batched_vehicle_step`, which ``jax.vmap`` s the same
  kernels built on ``jax.numpy`` over vehicles and wheels.

Wheels are ordered FL, FR, RL, RR.

Model summary (``docs/VEHICLES.md`` has the tests that hold it to road vehicles):

* **Suspension**: each corner casts a ray down the chassis z axis from the suspension's top
  onto the road surfaces (planes and boxes: slopes, ramps and bumps).
  The spring (with damping on the compression rate and a stiff bump stop past the travel),
  the axle's anti-roll bar and its roll centre's share of the lateral load transfer set the
  load, which the road returns along its own normal (from the ray hit), so body roll does
  not tilt the tire forces. No contact, no force.
* **Tires**: forward slip (slip ratio) and sideways slip (tan of the slip angle) go through
  Pacejka's Magic Formula per axle (load-sensitive friction and cornering stiffness,
  combined-slip weights, the pneumatic trail's aligning torque) or the paper's Unity-style
  curves, scaled by ``traction``, then limited together by a friction ellipse. The slips
  are *transient*:
  first-order relaxation-length dynamics of the contact patch (Pacejka, *Tire and Vehicle
  Dynamics*, ch. 7). At speed they settle to the steady slips within a fraction of a metre;
  at standstill they become a carcass spring, so that a braked car holds on a slope without
  creeping, which a plain slip model cannot do. The relaxation is integrated exactly, so
  it is stable at any speed for the 5 ms step.
* **Steering**: the road wheels follow the bicycle angle (Ackermann's for each) with the
  steering's lag, less its compliance under the moment of the lateral force about the
  kingpin.
* **Wheels** spin as their own degree of freedom: drive torque minus road torque, with brakes,
  hand brake and rolling resistance as friction torques that can hold the wheel still.
* **Powertrain**: torque curve, torque-converter launch, rev limiter, automatic 6-speed
  gearbox shifting on rpm with a throttle-dependent schedule and hysteresis, shift time,
  final drive and open differentials (equal torque left and right, a fixed front share).
  Traction control caps each wheel's drive torque, and ABS its brake torque, at what keeps
  its forward slip at the limit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np

GRAVITY = 9.81
RPM_PER_RAD_S = 60.0 / (2.0 * 3.141592653589793)
NUM_GEARS = 6
SHIFT_DWELL = 1.0  # s in a gear after a shift before the next may start
NO_HIT_DISTANCE = 1e6
SUNK_WHEEL_DEPTH = 1.0  # m a ray may start below a surface and still find it (> travel + radius)
MAX_TRANSIENT_SLIP = 2.0  # past both curves' asymptotes; keeps the state bounded
# Below this patch speed, kinematic slips are taken relative to it rather than to the
# vanishing road speed, so that a crawling wheel reads a small slip, not an infinite one.
SLIP_REFERENCE_SPEED = 1.0
ANTI_LOCK_MIN_SPEED = 1.5  # m/s


class VehicleArrays(NamedTuple):
    """Parameters of V vehicles, packed for the kernel (see :func:`maya_mj.vehicle.fleet`)."""

    mount_x: Any  # (V,4) wheel centre in the chassis frame, m
    mount_y: Any  # (V,4)
    mount_z: Any  # (V,) suspension top above the centre of mass, m
    radius: Any  # (V,)
    spin_inertia: Any  # (V,)
    travel: Any  # (V,)
    stiffness: Any  # (V,)
    damping: Any  # (V,)
    bump_stiffness: Any  # (V,)
    bump_damping: Any  # (V,) damping past the travel, N·s/m
    forward_curve: Any  # (V,4) extremum slip, extremum value, asymptote slip, asymptote value
    sideways_curve: Any  # (V,4)
    relaxation_length: Any  # (V,)
    deflection_damping: Any  # (V,)
    rolling_resistance: Any  # (V,)
    load_sensitivity: Any  # (V,)
    nominal_load: Any  # (V,) static load of one corner, N
    peak_torque: Any  # (V,)
    torque_rpm: Any  # (V,K) torque-curve breakpoints
    torque_fraction: Any  # (V,K)
    idle_rpm: Any  # (V,)
    redline_rpm: Any  # (V,)
    launch_rpm: Any  # (V,)
    gear_ratios: Any  # (V,6)
    reverse_ratio: Any  # (V,)
    final_drive: Any  # (V,)
    efficiency: Any  # (V,)
    upshift_rpm: Any  # (V,2) at zero and full throttle
    downshift_rpm: Any  # (V,2)
    shift_time: Any  # (V,)
    drive_share: Any  # (V,4) share of the gearbox output torque at each wheel
    engine_brake_torque: Any  # (V,)
    max_speed: Any  # (V,)
    brake_torque: Any  # (V,4) at full pedal
    handbrake_torque: Any  # (V,4) at full lever
    steer_max: Any  # (V,)
    steer_rate: Any  # (V,)
    wheelbase: Any  # (V,)
    track_front: Any  # (V,)
    drag_area: Any  # (V,)
    magic_formula: Any  # (V,) 1.0: the Magic Formula tyres; 0.0: the Unity curves
    magic: Any  # (V,4,len(MAGIC_FORMULA_FIELDS)) each wheel's Magic Formula coefficients
    tyre_curve: Any  # (V,4,2) int: the rows of the wheel's longitudinal and lateral curve shape
    # in the tyre curve table (see tyre_curve_table) the kernels are given beside these arrays
    roll_bar: Any  # (V,4) N per m of stroke difference to the axle's other wheel
    roll_transfer: Any  # (V,4) N on this wheel per N of its axle's lateral force (h_rc / track)
    steer_compliance: Any  # (V,4) rad per N·m about the kingpin (0 on unsteered wheels)
    caster_trail: Any  # (V,4) m, the kingpin's lead over the contact patch
    steer_lag: Any  # (V,) s, the road wheels' lag behind the steering


# The coefficients of :class:`maya_mj.vehicle.params.MagicFormula`, in their order in
# ``VehicleArrays.magic``.
MAGIC_FORMULA_FIELDS = (
    "nominal_load",
    "p_cx1",
    "p_dx1",
    "p_dx2",
    "p_ex1",
    "p_kx1",
    "p_cy1",
    "p_dy1",
    "p_dy2",
    "p_ey1",
    "p_ky1",
    "p_ky2",
    "r_bx1",
    "r_bx2",
    "r_by1",
    "r_by2",
    "trail",
    "trail_slip",
)

# Samples of each tabulated pure-slip curve. Linear interpolation between them stays within
# 1e-5 of the curve's peak over the slips the state allows (MAX_TRANSIENT_SLIP) for shape
# factors E up to 0.9 (tests/test_vehicle_handling.py).
TYRE_CURVE_POINTS = 2048


def pure_slip_curve(u: np.ndarray, c: float, e: float) -> np.ndarray:
    """Pacejka's pure-slip curve normalised to its peak, ``sin(C atan(u - E (u - atan u)))``,
    of the stiffness-scaled slip ``u = B x``."""
    return np.sin(c * np.arctan(u - e * (u - np.arctan(u))))


def tyre_curve_table(
    shapes: Sequence[tuple[float, float]], points: int = TYRE_CURVE_POINTS
) -> np.ndarray:
    """The curves of the shapes ``(C, E)`` sampled at ``u = t / (1 - t)``, ``t = k / points``:
    ``(len(shapes), points + 1)``, the last column the limit as ``u`` grows without bound.

    The kernels interpolate in this table instead of evaluating two arctangents and a sine
    per curve, which had made the Magic Formula a quarter of the CPU's force kernels. The
    map ``t`` packs all slips into [0, 1) and puts most samples where the curve bends. B and
    D (stiffness and peak) vary with the load; C and E are the tyre's, so a few shapes
    serve a whole fleet.
    """
    u = np.linspace(0.0, 1.0, points + 1)[:-1]
    u = u / (1.0 - u)
    return np.asarray(
        [np.append(pure_slip_curve(u, c, e), pure_slip_curve(np.array(1e15), c, e))
         for c, e in shapes],
        dtype=np.float64,
    ).reshape(len(shapes), points + 1)  # fmt: skip


(FZ0, PCX1, PDX1, PDX2, PEX1, PKX1, PCY1, PDY1, PDY2, PEY1, PKY1, PKY2, RBX1, RBX2, RBY1, RBY2,
 TRAIL, TRAIL_SLIP) = range(len(MAGIC_FORMULA_FIELDS))  # fmt: skip
MIN_FRICTION_SCALE = 0.3  # floor of the load-sensitive friction (1 + p_d2 dfz) at huge loads


class Conditions(NamedTuple):
    """Road and driver-aid scalars shared by all vehicles (see ``DrivingConditions``)."""

    grip_scale: float
    forward_slip_limit: float
    sideway_slip_limit: float
    anti_lock_brakes: float  # 1.0 on, 0.0 off
    air_density: float


class RoadSurfaces(NamedTuple):
    """The drivable geoms (planes and boxes) that the wheel rays hit, in the world frame."""

    is_box: Any  # (R,) bool; a plane otherwise
    position: Any  # (R,3)
    rotation: Any  # (R,3,3) geom-to-world
    half_size: Any  # (R,3) a plane's x, y half sizes; 0 for infinite


class Kinematics(NamedTuple):
    """Chassis state in the world frame; the chassis frame's origin is its centre of mass."""

    position: Any  # (V,3)
    rotation: Any  # (V,3,3) chassis-to-world
    velocity: Any  # (V,3)
    angular_velocity: Any  # (V,3)


class DriveState(NamedTuple):
    """The vehicle's own state beyond the rigid body: wheels, tire patches, gearbox."""

    wheel_speed: Any  # (V,4) rad/s
    forward_slip: Any  # (V,4) transient slip ratio
    sideways_slip: Any  # (V,4) transient tan(slip angle)
    compression: Any  # (V,4) suspension stroke, m: past the travel while on the bump stop
    steer: Any  # (V,) bicycle-model road-wheel angle, rad
    gear: Any  # (V,) int: -1 reverse, 1..6
    shift_timer: Any  # (V,) s left in the current shift and the dwell after it
    wheel_angle: Any  # (V,4) rad, each road wheel's angle as the steering's give leaves it
    lateral_force: Any  # (V,4) N, each tyre's lateral force of the step before


class Controls(NamedTuple):
    throttle: Any  # (V,) [-1, 1]; negative drives in reverse
    brake: Any  # (V,) [0, 1]
    handbrake: Any  # (V,) [0, 1]
    steering: Any  # (V,) [-1, 1]; positive steers left


class Telemetry(NamedTuple):
    normal_force: Any  # (V,4) N
    forward_force: Any  # (V,4) N, along the wheel's heading
    sideways_force: Any  # (V,4) N, to the wheel's left
    wheel_angle: Any  # (V,4) rad, positive to the left
    drive_torque: Any  # (V,4) N·m at the wheel
    engine_rpm: Any  # (V,)
    forward_slip: Any  # (V,4) slip ratio from wheel and road speeds
    sideways_slip: Any  # (V,4) lateral over forward patch speed (tan of the slip angle)
    contact: Any  # (V,4) bool
    skid: Any  # (V,4) bool


class VehicleKernels(NamedTuple):
    """The element kernels of one array namespace (see the module docstring)."""

    friction_curve: Callable
    magic_formula: Callable
    cast_ray: Callable
    suspension_compression: Callable
    vehicle_drive: Callable
    wheel_angle: Callable
    wheel_step: Callable
    aero_drag: Callable


# Indices into the tuple that :func:`wheel_step` returns.
WHEEL_OUTPUTS = (
    "wheel_speed",
    "forward_slip",
    "sideways_slip",
    "compression",
    "wheel_angle",
    "lateral_force",
    "force_x",
    "force_y",
    "force_z",
    "torque_x",
    "torque_y",
    "torque_z",
    "normal_force",
    "forward_force",
    "sideways_force",
    "drive_torque",
    "kinematic_forward",
    "kinematic_sideways",
    "contact",
    "skid",
)


def make_vehicle_step(xp: ModuleType, jit: Callable[[Callable], Callable] | None = None):
    """Build the element kernels for an array namespace (``numpy`` or ``jax.numpy``).

    ``jit`` compiles each function as it is defined (``numba.njit`` for the CPU backend, so
    that the functions can call each other in nopython mode); JAX needs none, since
    ``jax.jit`` traces through plain Python calls. Every kernel works on scalars, so under
    numba nothing is allocated, and under JAX it is mapped with ``vmap``.
    """
    compiled = jit or (lambda fn: fn)

    @compiled
    def clamp(x, lo, hi):
        return xp.minimum(xp.maximum(x, lo), hi)

    @compiled
    def friction_curve(slip, curve, v):
        """Force coefficient for |slip| on vehicle ``v``'s curve ``(V, 4)``: a cubic rise to
        the extremum, a smooth fall to the asymptote, then flat."""
        xe, ye = curve[v, 0], curve[v, 1]
        xa, ya = curve[v, 2], curve[v, 3]
        t = xp.minimum(slip / xe, 1.0)
        rise = ye * (1.5 * t - 0.5 * t * t * t)
        u = clamp((slip - xe) / (xa - xe), 0.0, 1.0)
        fall = ye + (ya - ye) * (u * u * (3.0 - 2.0 * u))
        return xp.where(slip < xe, rise, fall)

    @compiled
    def magic_curve(x, stiffness, c, d, curves, row):
        """Pacejka's pure-slip curve ``D sin(C atan(B x - E (B x - atan(B x))))`` with the
        slope ``stiffness`` = B C D at zero slip, interpolated in row ``row`` of ``curves``
        (:func:`tyre_curve_table`, which holds the shape E)."""
        b = stiffness / xp.maximum(c * d, 1e-9)
        u = b * x
        a = xp.abs(u)
        points = curves.shape[1] - 1
        q = a / (1.0 + a) * points
        # Clamped both ways: a NaN slip makes q NaN, whose int is the most negative one, and
        # numba does not check bounds; the NaN still reaches the force through q - i.
        i = xp.minimum(xp.maximum(xp.int32(q), 0), points - 1)
        below = curves[row, i]
        y = below + (q - i) * (curves[row, i + 1] - below)
        return d * xp.where(u < 0.0, -y, y)

    @compiled
    def magic_formula(forward_slip, sideways_slip, load, p, curves, v, w, grip_scale):
        """Wheel ``w``'s Magic Formula forces in combined slip: ``(Fx, Fy, peak Fx, peak Fy,
        pneumatic trail)``; ``sideways_slip`` is tan(slip angle), ``curves`` the tyre curve
        table that ``p.tyre_curve`` indexes."""
        mf = p.magic
        fz0 = mf[v, w, FZ0]
        dfz = load / fz0 - 1.0
        mu_x = mf[v, w, PDX1] * xp.maximum(1.0 + mf[v, w, PDX2] * dfz, MIN_FRICTION_SCALE)
        mu_y = mf[v, w, PDY1] * xp.maximum(1.0 + mf[v, w, PDY2] * dfz, MIN_FRICTION_SCALE)
        peak_x = mu_x * grip_scale * load
        peak_y = mu_y * grip_scale * load
        # sin(2 atan(q)) = 2 q / (1 + q²): the cornering stiffness's load dependence.
        q = load / (mf[v, w, PKY2] * fz0)
        cornering = mf[v, w, PKY1] * fz0 * 2.0 * q / (1.0 + q * q)
        rows = p.tyre_curve
        fx0 = magic_curve(forward_slip, mf[v, w, PKX1] * load, mf[v, w, PCX1], peak_x, curves,
                          rows[v, w, 0])  # fmt: skip
        fy0 = magic_curve(sideways_slip, cornering, mf[v, w, PCY1], peak_y, curves,
                          rows[v, w, 1])  # fmt: skip
        # The combined-slip weights cos(atan(B s)) = 1 / sqrt(1 + (B s)²), with B's own
        # cos(atan(.)) squared inside: one root each.
        kx = mf[v, w, RBX2] * forward_slip
        ky = mf[v, w, RBY2] * sideways_slip
        bxa = mf[v, w, RBX1] * sideways_slip
        byk = mf[v, w, RBY1] * forward_slip
        fx = fx0 / xp.sqrt(1.0 + bxa * bxa / (1.0 + kx * kx))
        fy = fy0 / xp.sqrt(1.0 + byk * byk / (1.0 + ky * ky))
        # cos(2 atan(r)) = (1 - r²) / (1 + r²): the trail shrinks and turns over with slip.
        r = sideways_slip / mf[v, w, TRAIL_SLIP]
        trail = mf[v, w, TRAIL] * (1.0 - r * r) / (1.0 + r * r)
        return fx, fy, peak_x, peak_y, trail

    @compiled
    def unity_tyre(forward_slip, sideways_slip, load, p, curves, v, w, grip_scale):
        """The paper's Unity curves, scaled by the load with a mild load sensitivity, in the
        shape of :func:`magic_formula`'s result (no trail)."""
        sensitivity = 1.0 - p.load_sensitivity[v] * (load / p.nominal_load[v] - 1.0)
        grip = load * grip_scale * clamp(sensitivity, 0.6, 1.3)
        fwd = grip * friction_curve(xp.abs(forward_slip), p.forward_curve, v)
        side = grip * friction_curve(xp.abs(sideways_slip), p.sideways_curve, v)
        return (
            fwd * xp.sign(forward_slip),
            side * xp.sign(sideways_slip),
            grip * p.forward_curve[v, 1],
            grip * p.sideways_curve[v, 1],
            0.0 * load,
        )

    if getattr(xp, "BRANCHES", False):
        # Scalar code: a real branch, so a wheel computes one tyre model, not both.
        @compiled
        def tyre_forces(magic, forward_slip, sideways_slip, load, p, curves, v, w, grip_scale):
            """(Fx, Fy, peak Fx, peak Fy, trail) of the vehicle's tyre model."""
            if magic:
                return magic_formula(forward_slip, sideways_slip, load, p, curves, v, w, grip_scale)
            return unity_tyre(forward_slip, sideways_slip, load, p, curves, v, w, grip_scale)
    else:

        @compiled
        def tyre_forces(magic, forward_slip, sideways_slip, load, p, curves, v, w, grip_scale):
            """(Fx, Fy, peak Fx, peak Fy, trail) of the vehicle's tyre model."""
            a = magic_formula(forward_slip, sideways_slip, load, p, curves, v, w, grip_scale)
            b = unity_tyre(forward_slip, sideways_slip, load, p, curves, v, w, grip_scale)
            return tuple(xp.where(magic, x, y) for x, y in zip(a, b, strict=True))

    @compiled
    def cast_ray(ox, oy, oz, dx, dy, dz, road):
        """Distance to the nearest road surface along one ray, and the surface normal there.

        A ray that hits nothing reports ``NO_HIT_DISTANCE`` and a zero normal. Planes are hit
        from above (their +z side), boxes on any face (slab method). A ray that starts just
        inside a surface reports a small negative distance, so that a sunk wheel meets its
        bump stop.
        """
        best = NO_HIT_DISTANCE + 0.0 * ox
        nx, ny, nz = 0.0 * ox, 0.0 * ox, 0.0 * ox
        for k in range(road.is_box.shape[0]):
            r = road.rotation[k]
            px, py, pz = (
                ox - road.position[k, 0],
                oy - road.position[k, 1],
                oz - road.position[k, 2],
            )
            if road.is_box[k]:
                t_near = -NO_HIT_DISTANCE + 0.0 * ox
                t_far = NO_HIT_DISTANCE + 0.0 * ox
                hx, hy, hz = 0.0 * ox, 0.0 * ox, 0.0 * ox
                for j in range(3):
                    # Along the box's axis j: o' = R^T (o - p), d' = R^T d.
                    o = px * r[0, j] + py * r[1, j] + pz * r[2, j]
                    d = dx * r[0, j] + dy * r[1, j] + dz * r[2, j]
                    safe = xp.where(xp.abs(d) > 1e-12, d, 1e-12)
                    t1 = (-road.half_size[k, j] - o) / safe
                    t2 = (road.half_size[k, j] - o) / safe
                    lo, hi = xp.minimum(t1, t2), xp.maximum(t1, t2)
                    # The entry face's outward normal points against the ray.
                    entry = lo > t_near
                    outward = -xp.sign(safe)
                    hx = xp.where(entry, outward * r[0, j], hx)
                    hy = xp.where(entry, outward * r[1, j], hy)
                    hz = xp.where(entry, outward * r[2, j], hz)
                    t_near = xp.maximum(t_near, lo)
                    t_far = xp.minimum(t_far, hi)
                t = t_near
                ok = (t_near <= t_far) & (t_far > 0.0) & (t_near > -SUNK_WHEEL_DEPTH)
            else:
                o_x = px * r[0, 0] + py * r[1, 0] + pz * r[2, 0]
                o_y = px * r[0, 1] + py * r[1, 1] + pz * r[2, 1]
                o_z = px * r[0, 2] + py * r[1, 2] + pz * r[2, 2]
                d_x = dx * r[0, 0] + dy * r[1, 0] + dz * r[2, 0]
                d_y = dx * r[0, 1] + dy * r[1, 1] + dz * r[2, 1]
                d_z = dx * r[0, 2] + dy * r[1, 2] + dz * r[2, 2]
                safe = xp.where(d_z < -1e-12, d_z, -1e-12)
                t = -o_z / safe
                half_x, half_y = road.half_size[k, 0], road.half_size[k, 1]
                inside = ((half_x <= 0.0) | (xp.abs(o_x + t * d_x) <= half_x)) & (
                    (half_y <= 0.0) | (xp.abs(o_y + t * d_y) <= half_y)
                )
                ok = (d_z < -1e-12) & (t > -SUNK_WHEEL_DEPTH) & inside
                hx, hy, hz = r[0, 2] + 0.0 * ox, r[1, 2] + 0.0 * ox, r[2, 2] + 0.0 * ox
            closer = ok & (t < best)
            best = xp.where(closer, t, best)
            nx = xp.where(closer, hx, nx)
            ny = xp.where(closer, hy, ny)
            nz = xp.where(closer, hz, nz)
        return best, nx, ny, nz

    @compiled
    def suspension_compression(ray_distance, p, v):
        """Compression (m, > 0 in contact) from the ray distance (negative: wheel sunk)."""
        return p.travel[v] - (ray_distance - p.radius[v])

    @compiled
    def gear_ratio(gear, p, v):
        ratio = -p.reverse_ratio[v] * (gear < 0)
        for k in range(NUM_GEARS):
            ratio = ratio + p.gear_ratios[v, k] * (gear == k + 1)
        return ratio * p.final_drive[v]

    @compiled
    def engine_torque_fraction(rpm, p, v):
        """Piecewise-linear torque curve, held flat past its ends."""
        fraction = p.torque_fraction[v, 0] + 0.0 * rpm
        for k in range(p.torque_rpm.shape[1] - 1):
            r0, r1 = p.torque_rpm[v, k], p.torque_rpm[v, k + 1]
            f0, f1 = p.torque_fraction[v, k], p.torque_fraction[v, k + 1]
            w = clamp((rpm - r0) / (r1 - r0), 0.0, 1.0)
            fraction = xp.where(rpm >= r0, f0 + w * (f1 - f0), fraction)
        return fraction

    @compiled
    def vehicle_drive(v, kin, state, controls, p, dt):
        """Steering and powertrain of vehicle ``v`` for this step.

        Returns ``(steer, left_angle, right_angle, gear, shift_timer, engine_rpm,
        axle_torque)``: the rate-limited bicycle steer angle, the front wheels' Ackermann
        angles, the gearbox state, and the torque at the wheels (before the differential's
        split and traction control).
        """
        # Steering: rate-limited, then Ackermann (the inner front wheel turns tighter).
        target = controls.steering[v] * p.steer_max[v]
        step = p.steer_rate[v] * dt
        steer = state.steer[v] + clamp(target - state.steer[v], -step, step)
        tan_d = xp.tan(steer)
        length, half_track = p.wheelbase[v], 0.5 * p.track_front[v]
        left_angle = xp.arctan(length * tan_d / (length - half_track * tan_d))
        right_angle = xp.arctan(length * tan_d / (length + half_track * tan_d))

        rot, vel = kin.rotation, kin.velocity
        forward_speed = (
            vel[v, 0] * rot[v, 0, 0] + vel[v, 1] * rot[v, 1, 0] + vel[v, 2] * rot[v, 2, 0]
        )
        throttle = controls.throttle[v]
        pedal = xp.abs(throttle)
        gear = state.gear[v]
        gear = xp.where((throttle < 0.0) & (forward_speed < 1.0), -1, gear)
        gear = xp.where((throttle > 0.0) & (gear < 0) & (forward_speed > -1.0), 1, gear)

        # Upshift on the faster of road and engine speed (protecting the engine when the
        # wheels spin), downshift on the slower: wheelspin then cannot make the gearbox hunt.
        carrier_speed = (
            p.drive_share[v, 0] * state.wheel_speed[v, 0]
            + p.drive_share[v, 1] * state.wheel_speed[v, 1]
            + p.drive_share[v, 2] * state.wheel_speed[v, 2]
            + p.drive_share[v, 3] * state.wheel_speed[v, 3]
        )
        ratio = xp.abs(gear_ratio(gear, p, v))
        road_rpm = xp.abs(forward_speed) / p.radius[v] * ratio * RPM_PER_RAD_S
        wheel_rpm = xp.abs(carrier_speed) * ratio * RPM_PER_RAD_S
        # A convex shift map: early, economical shifts at part throttle, late ones (and
        # kick-down) near full throttle.
        map_position = pedal * pedal
        up = p.upshift_rpm[v, 0] + (p.upshift_rpm[v, 1] - p.upshift_rpm[v, 0]) * map_position
        down = (
            p.downshift_rpm[v, 0] + (p.downshift_rpm[v, 1] - p.downshift_rpm[v, 0]) * map_position
        )
        # The timer runs through the shift's torque gap and then a dwell in the new gear, as
        # a gearbox controller's: without it, a part-throttle upshift and the kick-down the
        # speed controller asks for in the weaker gear chased each other (an SUV at 7 m/s
        # shifted 1-2-1 three times a second and did not speed up).
        ready = (state.shift_timer[v] <= 0.0) & (gear > 0)
        upshift = ready & (xp.maximum(road_rpm, wheel_rpm) > up) & (gear < NUM_GEARS)
        downshift = ready & (xp.minimum(road_rpm, wheel_rpm) < down) & (gear > 1)
        gear = gear + xp.where(upshift, 1, 0) - xp.where(downshift, 1, 0)
        shift_timer = xp.where(
            upshift | downshift,
            p.shift_time[v] + SHIFT_DWELL,
            xp.maximum(state.shift_timer[v] - dt, 0.0),
        )

        ratio = gear_ratio(gear, p, v)
        coupled_rpm = xp.abs(carrier_speed * ratio) * RPM_PER_RAD_S
        # The torque converter lets the engine run up to its stall speed at a standstill.
        engine_rpm = xp.maximum(
            coupled_rpm, p.idle_rpm[v] + pedal * (p.launch_rpm[v] - p.idle_rpm[v])
        )
        drive = pedal * p.peak_torque[v] * engine_torque_fraction(engine_rpm, p, v)
        drive = xp.where(engine_rpm < p.redline_rpm[v], drive * p.efficiency[v], 0.0)
        # Electronic speed limiter, faded over the last 1 m/s.
        drive = drive * clamp(p.max_speed[v] - xp.abs(forward_speed), 0.0, 1.0)
        drive = xp.where(shift_timer > SHIFT_DWELL, 0.0, drive)
        # Engine drag with the throttle closed, only while the wheels turn the engine.
        drag = (
            (1.0 - pedal)
            * p.engine_brake_torque[v]
            * xp.minimum(engine_rpm / p.redline_rpm[v], 1.0)
        )
        drag = xp.where(coupled_rpm > p.idle_rpm[v], drag, 0.0) * xp.sign(carrier_speed * ratio)
        axle_torque = (drive - drag) * ratio
        return steer, left_angle, right_angle, gear, shift_timer, engine_rpm, axle_torque

    @compiled
    def wheel_angle(w, left_angle, right_angle):
        """Road-wheel angle of wheel ``w``: the fronts steer, the rears are fixed."""
        return xp.where(w == 0, left_angle, xp.where(w == 1, right_angle, 0.0))

    @compiled
    def wheel_step(v, w, kin, road, state, controls, p, curves, cond, dt, angle, axle_torque):
        """Advance wheel ``w`` of vehicle ``v`` by ``dt``; its share of the chassis wrench.

        ``angle`` is the wheel's road-wheel angle, ``axle_torque`` the vehicle's drive torque
        from :func:`vehicle_drive` and ``curves`` the tyre curve table. Returns the tuple
        named by ``WHEEL_OUTPUTS``: the wheel's new state, its force on the chassis and that
        force's torque about the centre of mass (world frame), and its telemetry.
        """
        rot = kin.rotation
        ex0, ex1, ex2 = rot[v, 0, 0], rot[v, 1, 0], rot[v, 2, 0]
        ey0, ey1, ey2 = rot[v, 0, 1], rot[v, 1, 1], rot[v, 2, 1]
        ez0, ez1, ez2 = rot[v, 0, 2], rot[v, 1, 2], rot[v, 2, 2]
        mx, my, mz = p.mount_x[v, w], p.mount_y[v, w], p.mount_z[v]
        radius, travel = p.radius[v], p.travel[v]

        # Suspension, from a ray cast down the chassis z axis from the suspension top.
        pos = kin.position
        ray_distance, gx, gy, gz = cast_ray(
            pos[v, 0] + ex0 * mx + ey0 * my + ez0 * mz,
            pos[v, 1] + ex1 * mx + ey1 * my + ez1 * mz,
            pos[v, 2] + ex2 * mx + ey2 * my + ez2 * mz,
            -ez0,
            -ez1,
            -ez2,
            road,
        )
        compression = suspension_compression(ray_distance, p, v)
        contact = compression > 0.0
        # The state keeps the compression into the bump stop too, so that it is damped.
        stroke = clamp(compression, 0.0, travel + radius)
        rate = (stroke - state.compression[v, w]) / dt
        spring = xp.minimum(stroke, travel)
        bump = stroke - spring
        # The anti-roll bar, against the axle's other wheel (w ^ 1) as it stood at the start
        # of the step, as every wheel sees it on both backends.
        partner = xp.minimum(state.compression[v, w ^ 1], travel)
        # The roll centre: the links carry the part h_rc / track of the axle's lateral force
        # (of the step before) to the outside wheel without rolling the body, so the springs
        # and bars take only the rest of the load transfer.
        axle_lateral = state.lateral_force[v, w] + state.lateral_force[v, w ^ 1]
        geometric = p.roll_transfer[v, w] * axle_lateral
        load = (
            p.stiffness[v] * spring
            + p.damping[v] * rate
            + (p.bump_stiffness[v] * bump + p.bump_damping[v] * rate) * (bump > 0.0)
            + p.roll_bar[v, w] * (spring - partner)
            + geometric
        )
        normal = xp.where(contact, xp.maximum(load, 0.0), 0.0)

        # Road frame at the patch: the ground normal from the ray (the chassis z axis where
        # the ray found nothing), the wheel's heading laid into the road plane, and its left.
        hit = ray_distance < NO_HIT_DISTANCE
        up0, up1, up2 = xp.where(hit, gx, ez0), xp.where(hit, gy, ez1), xp.where(hit, gz, ez2)
        # The road wheel stands at its angle of the step before (see below).
        steered = state.wheel_angle[v, w]
        cos_a, sin_a = xp.cos(steered), xp.sin(steered)
        aim0, aim1, aim2 = (
            cos_a * ex0 + sin_a * ey0,
            cos_a * ex1 + sin_a * ey1,
            cos_a * ex2 + sin_a * ey2,
        )
        along = aim0 * up0 + aim1 * up1 + aim2 * up2
        h0, h1, h2 = aim0 - along * up0, aim1 - along * up1, aim2 - along * up2
        norm = xp.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        h0, h1, h2 = h0 / norm, h1 / norm, h2 / norm
        l0, l1, l2 = up1 * h2 - up2 * h1, up2 * h0 - up0 * h2, up0 * h1 - up1 * h0

        # Contact patch: below the mount by the ray distance; its velocity in the wheel axes.
        low = mz - (travel + radius - compression)
        a0, a1, a2 = (
            ex0 * mx + ey0 * my + ez0 * low,
            ex1 * mx + ey1 * my + ez1 * low,
            ex2 * mx + ey2 * my + ez2 * low,
        )
        vel, omega = kin.velocity, kin.angular_velocity
        w0, w1, w2 = omega[v, 0], omega[v, 1], omega[v, 2]
        pv0 = vel[v, 0] + w1 * a2 - w2 * a1
        pv1 = vel[v, 1] + w2 * a0 - w0 * a2
        pv2 = vel[v, 2] + w0 * a1 - w1 * a0
        vx = pv0 * h0 + pv1 * h1 + pv2 * h2
        vy = pv0 * l0 + pv1 * l1 + pv2 * l2

        # Transient slips: exact solution of sigma * ds/dt + |vx| * s = slip velocity.
        sigma = p.relaxation_length[v]
        decay = xp.abs(vx) / sigma
        keep = xp.exp(-decay * dt)
        gain = xp.where(decay * dt > 1e-9, (1.0 - keep) / xp.maximum(decay, 1e-12), dt) / sigma
        speed = state.wheel_speed[v, w]
        slip_velocity = speed * radius - vx
        forward_slip = state.forward_slip[v, w] * keep + slip_velocity * gain
        sideways_slip = state.sideways_slip[v, w] * keep - vy * gain
        forward_slip = xp.where(
            contact, clamp(forward_slip, -MAX_TRANSIENT_SLIP, MAX_TRANSIENT_SLIP), 0.0
        )
        sideways_slip = xp.where(
            contact, clamp(sideways_slip, -MAX_TRANSIENT_SLIP, MAX_TRANSIENT_SLIP), 0.0
        )

        # Tire forces: the Magic Formula or the Unity curves, carcass damping, and a friction
        # ellipse on what the damping adds.
        fwd, side, peak_fwd, peak_side, trail = tyre_forces(
            p.magic_formula[v] > 0.5, forward_slip, sideways_slip, normal, p, curves, v, w,
            cond.grip_scale,
        )  # fmt: skip
        carcass = p.deflection_damping[v] * normal
        fwd = fwd + carcass * (slip_velocity - xp.abs(vx) * forward_slip)
        side = side - carcass * (vy + xp.abs(vx) * sideways_slip)
        fwd_usage = fwd / xp.maximum(peak_fwd, 1e-9)
        side_usage = side / xp.maximum(peak_side, 1e-9)
        ellipse = xp.sqrt(fwd_usage * fwd_usage + side_usage * side_usage)
        scale = xp.where(ellipse > 1.0, 1.0 / xp.maximum(ellipse, 1e-12), 1.0)
        fwd, side = fwd * scale, side * scale

        # Kinematic slips, what a wheel-speed sensor sees: traction control, ABS and the
        # skid flag use them.
        reference_speed = xp.maximum(xp.abs(vx), SLIP_REFERENCE_SPEED)
        limit = cond.forward_slip_limit
        road_torque = radius * fwd
        spin_up = (vx + limit * reference_speed) / radius
        spin_down = (vx - limit * reference_speed) / radius
        rolling = p.rolling_resistance[v] * normal * radius

        # Traction control: never more drive torque than brings the wheel to the forward
        # slip limit within this step (a dead-beat limiter, stable at any dt).
        drive = axle_torque * p.drive_share[v, w]
        inertia = p.spin_inertia[v]
        inertia_rate = inertia / dt
        forward_cap = (spin_up - speed) * inertia_rate + road_torque + rolling
        reverse_cap = (spin_down - speed) * inertia_rate + road_torque - rolling
        drive = xp.where(
            drive > 0.0,
            xp.minimum(drive, xp.maximum(forward_cap, 0.0)),
            xp.maximum(drive, xp.minimum(reverse_cap, 0.0)),
        )
        drive = xp.where(contact, drive, 0.0)

        # Brakes, with ABS the same way round: no more brake torque than lets the wheel slow
        # to the slip limit within this step. Below walking pace ABS lets the wheel lock, so
        # that the vehicle stops and holds. The hand brake is never modulated.
        free_speed = speed + dt * (drive - road_torque) / inertia
        brake = controls.brake[v] * p.brake_torque[v, w]
        rolling_wheel = xp.abs(vx) > ANTI_LOCK_MIN_SPEED
        anti_lock = xp.where(vx > 0.0, free_speed - spin_down, spin_up - free_speed)
        anti_lock = xp.maximum(anti_lock, 0.0) * inertia_rate
        brake = xp.where(
            rolling_wheel & (cond.anti_lock_brakes > 0.0), xp.minimum(brake, anti_lock), brake
        )
        resist = brake + controls.handbrake[v] * p.handbrake_torque[v, w] + rolling

        # Wheel spin: the friction torques hold the wheel still unless the rest overcomes them.
        stop = dt * resist / inertia
        wheel_speed = xp.where(
            xp.abs(free_speed) <= stop, 0.0, free_speed - xp.sign(free_speed) * stop
        )
        kinematic_forward = (wheel_speed * radius - vx) / reference_speed
        kinematic_sideways = vy / reference_speed
        skid = contact & (
            (xp.abs(kinematic_forward) > cond.forward_slip_limit)
            | (xp.abs(kinematic_sideways) > cond.sideway_slip_limit)
        )

        # The road pushes along its normal and, in its plane, with the tire; the lateral
        # force acts the trail t behind the patch (the aligning torque -t side up).
        f0 = normal * up0 + fwd * h0 + side * l0
        f1 = normal * up1 + fwd * h1 + side * l1
        f2 = normal * up2 + fwd * h2 + side * l2
        align = trail * side
        # The road wheel follows the steering's angle with the steering system's lag, less
        # its compliance: the lateral force acts behind the kingpin by the pneumatic and the
        # caster trail, and that moment turns the wheel back against the steering's
        # stiffness. Compliance is most of a road car's understeer in the linear range, and
        # it fades with the trail as the tyre nears its limit.
        yielded = -p.steer_compliance[v, w] * side * (trail + p.caster_trail[v, w])
        # The lag stepped by implicit Euler: stable at any step, and no exp per wheel.
        wheel_angle = steered + dt / (p.steer_lag[v] + dt) * (angle + yielded - steered)
        return (
            wheel_speed,
            forward_slip,
            sideways_slip,
            stroke,
            wheel_angle,
            side,
            f0,
            f1,
            f2,
            a1 * f2 - a2 * f1 - align * up0,
            a2 * f0 - a0 * f2 - align * up1,
            a0 * f1 - a1 * f0 - align * up2,
            normal,
            fwd,
            side,
            drive,
            kinematic_forward,
            kinematic_sideways,
            contact,
            skid,
        )

    @compiled
    def aero_drag(v, kin, p, cond):
        """Air drag on vehicle ``v``, against its velocity (world frame)."""
        vel = kin.velocity
        v0, v1, v2 = vel[v, 0], vel[v, 1], vel[v, 2]
        drag = -0.5 * cond.air_density * p.drag_area[v] * xp.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        return drag * v0, drag * v1, drag * v2

    return VehicleKernels(
        friction_curve,
        magic_formula,
        cast_ray,
        suspension_compression,
        vehicle_drive,
        wheel_angle,
        wheel_step,
        aero_drag,
    )


def make_batched_vehicle_step(curves: np.ndarray):
    """The whole-fleet step on JAX arrays: the element kernels under ``jax.vmap``.

    ``curves`` is the tyre curve table (:func:`tyre_curve_table`) that ``p.tyre_curve``
    indexes. Returns ``vehicle_step(kin, road, state, controls, p, cond, dt) -> (force (V,3),
    torque (V,3), new_state, telemetry)``, pure and traceable under ``jit``. ``road`` must
    be concrete (numpy): the ray caster unrolls over its surfaces.
    """
    import jax
    import jax.numpy as jnp

    kernels = make_vehicle_step(jnp)
    curves = jnp.asarray(curves)

    def vehicle_step(kin, road, state, controls, p, cond, dt):
        vehicles = jnp.arange(kin.position.shape[0])
        wheels = jnp.arange(4)
        drive = jax.vmap(lambda v: kernels.vehicle_drive(v, kin, state, controls, p, dt))(vehicles)
        steer, left_angle, right_angle, gear, shift_timer, engine_rpm, axle_torque = drive

        def wheel(v, w):
            angle = kernels.wheel_angle(w, left_angle[v], right_angle[v])
            return kernels.wheel_step(
                v, w, kin, road, state, controls, p, curves, cond, dt, angle, axle_torque[v]
            )

        out = dict(
            zip(
                WHEEL_OUTPUTS,
                jax.vmap(lambda v: jax.vmap(lambda w: wheel(v, w))(wheels))(vehicles),
                strict=True,
            )
        )
        drag = jax.vmap(lambda v: kernels.aero_drag(v, kin, p, cond))(vehicles)
        force = jnp.stack(
            [out[f"force_{a}"].sum(axis=1) + drag[i] for i, a in enumerate("xyz")], axis=-1
        )
        torque = jnp.stack([out[f"torque_{a}"].sum(axis=1) for a in "xyz"], axis=-1)
        new_state = DriveState(
            out["wheel_speed"],
            out["forward_slip"],
            out["sideways_slip"],
            out["compression"],
            steer,
            gear,
            shift_timer,
            out["wheel_angle"],
            out["lateral_force"],
        )
        angles = state.wheel_angle
        telemetry = Telemetry(
            out["normal_force"],
            out["forward_force"],
            out["sideways_force"],
            angles,
            out["drive_torque"],
            engine_rpm,
            out["kinematic_forward"],
            out["kinematic_sideways"],
            out["contact"],
            out["skid"],
        )
        return force, torque, new_state, telemetry

    return vehicle_step
