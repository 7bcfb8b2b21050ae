"""Vehicle force model: suspension, slip-based tires, powertrain and brakes, as one pure step.

Everything here is a pure function of (kinematics, state, controls, parameters) on arrays
of shape ``(V,)`` (per vehicle) or ``(V, 4)`` (per wheel, ordered FL, FR, RL, RR). The
functions are written once against an array namespace ``xp`` and built by
:func:`make_vehicle_step`: the CPU backend compiles ``make_vehicle_step(numpy)`` with numba,
and the MJX backend traces ``make_vehicle_step(jax.numpy)`` under ``jit``/``vmap``. The two
backends therefore share one source of physics.

Model summary (a vehicle engineer's reading of Unity's WheelCollider, which the paper used):

* **Suspension**: each corner casts a ray down the chassis z axis from the suspension's top
  onto the road surfaces (planes and boxes: slopes, ramps and bumps).
  The spring (with damping on the compression rate and a stiff bump stop past the travel)
  sets the load, which the road returns along its own normal (from the ray hit), so body
  roll does not tilt the tire forces. No contact, no force.
* **Tires**: forward slip (slip ratio) and sideways slip (tan of the slip angle) go through
  Unity-style extremum/asymptote friction curves, scaled by load, ``traction`` and a mild
  load sensitivity, then limited together by a friction ellipse. The slips are *transient*:
  first-order relaxation-length dynamics of the contact patch (Pacejka, *Tire and Vehicle
  Dynamics*, ch. 7). At speed they settle to the steady slips within a fraction of a metre;
  at standstill they become a carcass spring, so that a braked car holds on a slope without
  creeping, which a plain slip model cannot do. The relaxation is integrated exactly, so
  it is stable at any speed for the 5 ms step.
* **Wheels** spin as their own degree of freedom: drive torque minus road torque, with brakes,
  hand brake and rolling resistance as friction torques that can hold the wheel still.
* **Powertrain**: torque curve, torque-converter launch, rev limiter, automatic 6-speed
  gearbox shifting on rpm with a throttle-dependent schedule and hysteresis, shift time,
  final drive and open differentials (equal torque left and right, a fixed front share).
  Traction control caps each wheel's drive torque, and ABS its brake torque, at what keeps
  its forward slip at the limit.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType
from typing import Any, NamedTuple

GRAVITY = 9.81
RPM_PER_RAD_S = 60.0 / (2.0 * 3.141592653589793)
NUM_GEARS = 6
NO_HIT_DISTANCE = 1e6
SUNK_WHEEL_DEPTH = 0.5  # m a ray may start below a surface and still find it
MAX_TRANSIENT_SLIP = 2.0  # past both curves' asymptotes; keeps the state bounded
# Below this patch speed, kinematic slips are taken relative to it rather than to the
# vanishing road speed, so that a crawling wheel reads a small slip, not an infinite one.
SLIP_REFERENCE_SPEED = 1.0
ANTI_LOCK_MIN_SPEED = 1.5  # m/s


class VehicleArrays(NamedTuple):
    """Parameters of V vehicles, packed for the kernel (see :func:`maya_mj.vehicle.fleet`)."""

    mount_x: Any  # (V,4) wheel centre in the chassis frame, m
    mount_y: Any  # (V,4)
    mount_z: Any  # (V,1) suspension top above the centre of mass, m
    radius: Any  # (V,1)
    spin_inertia: Any  # (V,1)
    travel: Any  # (V,1)
    stiffness: Any  # (V,1)
    damping: Any  # (V,1)
    bump_stiffness: Any  # (V,1)
    forward_curve: Any  # (V,4) extremum slip, extremum value, asymptote slip, asymptote value
    sideways_curve: Any  # (V,4)
    relaxation_length: Any  # (V,1)
    deflection_damping: Any  # (V,1)
    rolling_resistance: Any  # (V,1)
    load_sensitivity: Any  # (V,1)
    nominal_load: Any  # (V,1) static load of one corner, N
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
    compression: Any  # (V,4) suspension compression, m
    steer: Any  # (V,) bicycle-model road-wheel angle, rad
    gear: Any  # (V,) int: -1 reverse, 1..6
    shift_timer: Any  # (V,) s left in the current shift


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


def make_vehicle_step(xp: ModuleType, jit: Callable[[Callable], Callable] | None = None):
    """Build the vehicle step for an array namespace (``numpy`` or ``jax.numpy``).

    ``jit`` compiles each function as it is defined (``numba.njit`` for the CPU backend, so
    that the functions can call each other in nopython mode); JAX needs none, since
    ``jax.jit`` traces through plain Python calls.

    Returns ``(friction_curve, cast_wheel_rays, suspension_compression, vehicle_step)``.
    """
    compiled = jit or (lambda fn: fn)

    @compiled
    def friction_curve(slip, curve):
        """Force coefficient for |slip|: a cubic rise to the extremum, a smooth fall to the
        asymptote, then flat. ``curve`` is (..., 4) broadcastable against ``slip``."""
        xe, ye = curve[:, 0:1], curve[:, 1:2]
        xa, ya = curve[:, 2:3], curve[:, 3:4]
        t = xp.minimum(slip / xe, 1.0)
        rise = ye * (1.5 * t - 0.5 * t * t * t)
        u = xp.minimum(xp.maximum((slip - xe) / (xa - xe), 0.0), 1.0)
        fall = ye + (ya - ye) * (u * u * (3.0 - 2.0 * u))
        return xp.where(slip < xe, rise, fall)

    @compiled
    def cast_wheel_rays(origin, direction, road):
        """Distance (V,4) to the nearest road surface along each ray and the surface normal.

        A ray that hits nothing reports ``NO_HIT_DISTANCE``.

        ``origin`` and ``direction`` are 3-lists of (V,4) arrays. Planes are hit from above
        (their +z side), boxes on any face (slab method). A ray that starts just inside a
        surface reports a small negative distance, so that a sunk wheel meets its bump stop.
        """
        best = xp.zeros_like(origin[0]) + NO_HIT_DISTANCE
        normal = [xp.zeros_like(origin[0]) for _ in range(3)]
        for k in range(road.is_box.shape[0]):
            rot = road.rotation[k]
            rel = [origin[i] - road.position[k, i] for i in range(3)]
            # Into the geom's frame: o' = R^T (o - p), d' = R^T d.
            o = [rel[0] * rot[0, j] + rel[1] * rot[1, j] + rel[2] * rot[2, j] for j in range(3)]
            d = [
                direction[0] * rot[0, j] + direction[1] * rot[1, j] + direction[2] * rot[2, j]
                for j in range(3)
            ]
            half = road.half_size[k]
            if road.is_box[k]:
                t_near = xp.zeros_like(o[0]) - NO_HIT_DISTANCE
                t_far = xp.zeros_like(o[0]) + NO_HIT_DISTANCE
                face = [xp.zeros_like(o[0]) for _ in range(3)]
                for j in range(3):
                    safe = xp.where(xp.abs(d[j]) > 1e-12, d[j], 1e-12)
                    t1 = (-half[j] - o[j]) / safe
                    t2 = (half[j] - o[j]) / safe
                    lo = xp.minimum(t1, t2)
                    hi = xp.maximum(t1, t2)
                    entry = lo > t_near
                    # The entry face's outward normal points against the ray.
                    for i in range(3):
                        face[i] = xp.where(entry, -xp.sign(safe) * rot[i, j] * 1.0, face[i])
                    t_near = xp.maximum(t_near, lo)
                    t_far = xp.minimum(t_far, hi)
                t = t_near
                ok = (t_near <= t_far) & (t_far > 0.0) & (t_near > -SUNK_WHEEL_DEPTH)
                hit_normal = face
            else:
                safe = xp.where(d[2] < -1e-12, d[2], -1e-12)
                t = -o[2] / safe
                px, py = o[0] + t * d[0], o[1] + t * d[1]
                inside = ((half[0] <= 0.0) | (xp.abs(px) <= half[0])) & (
                    (half[1] <= 0.0) | (xp.abs(py) <= half[1])
                )
                ok = (d[2] < -1e-12) & (t > -SUNK_WHEEL_DEPTH) & inside
                hit_normal = [rot[0, 2] + 0.0 * t, rot[1, 2] + 0.0 * t, rot[2, 2] + 0.0 * t]
            closer = ok & (t < best)
            best = xp.where(closer, t, best)
            for i in range(3):
                normal[i] = xp.where(closer, hit_normal[i], normal[i])
        return best, normal

    @compiled
    def suspension_compression(ray_distance, p):
        """Compression (m, > 0 in contact) from the ray distance (negative: wheel sunk)."""
        return p.travel - (ray_distance - p.radius)

    @compiled
    def ackermann(steer, p):
        """Road-wheel angles (V,4): the inner front wheel turns tighter, the rears are fixed."""
        tan_d = xp.tan(steer)
        length, half_track = p.wheelbase, 0.5 * p.track_front
        left = xp.arctan(length * tan_d / (length - half_track * tan_d))
        right = xp.arctan(length * tan_d / (length + half_track * tan_d))
        zero = 0.0 * steer
        return xp.stack((left, right, zero, zero), axis=-1)

    @compiled
    def gear_ratio(gear, p):
        ratio = -p.reverse_ratio * (gear < 0)
        for k in range(NUM_GEARS):
            ratio = ratio + p.gear_ratios[:, k] * (gear == k + 1)
        return ratio * p.final_drive

    @compiled
    def engine_torque_fraction(rpm, p):
        """Piecewise-linear torque curve, held flat past its ends."""
        fraction = p.torque_fraction[:, 0] + 0.0 * rpm
        for k in range(p.torque_rpm.shape[1] - 1):
            r0, r1 = p.torque_rpm[:, k], p.torque_rpm[:, k + 1]
            f0, f1 = p.torque_fraction[:, k], p.torque_fraction[:, k + 1]
            w = xp.minimum(xp.maximum((rpm - r0) / (r1 - r0), 0.0), 1.0)
            fraction = xp.where(rpm >= r0, f0 + w * (f1 - f0), fraction)
        return fraction

    @compiled
    def powertrain(state, controls, forward_speed, p, dt):
        """Gear choice and wheel drive torques (V,4) before traction control."""
        throttle = controls.throttle
        pedal = xp.abs(throttle)
        gear = state.gear
        gear = xp.where((throttle < 0.0) & (forward_speed < 1.0), -1, gear)
        gear = xp.where((throttle > 0.0) & (gear < 0) & (forward_speed > -1.0), 1, gear)

        # Upshift on the faster of road and engine speed (protecting the engine when the
        # wheels spin), downshift on the slower: wheelspin then cannot make the gearbox hunt.
        ratio = xp.abs(gear_ratio(gear, p))
        road_rpm = xp.abs(forward_speed) / p.radius[:, 0] * ratio * RPM_PER_RAD_S
        wheel_rpm = xp.abs(xp.sum(p.drive_share * state.wheel_speed, axis=1)) * ratio
        wheel_rpm = wheel_rpm * RPM_PER_RAD_S
        # A convex shift map: early, economical shifts at part throttle, late ones (and
        # kick-down) near full throttle.
        map_position = pedal * pedal
        up = p.upshift_rpm[:, 0] + (p.upshift_rpm[:, 1] - p.upshift_rpm[:, 0]) * map_position
        down = (
            p.downshift_rpm[:, 0] + (p.downshift_rpm[:, 1] - p.downshift_rpm[:, 0]) * map_position
        )
        ready = (state.shift_timer <= 0.0) & (gear > 0)
        upshift = ready & (xp.maximum(road_rpm, wheel_rpm) > up) & (gear < NUM_GEARS)
        downshift = ready & (xp.minimum(road_rpm, wheel_rpm) < down) & (gear > 1)
        gear = gear + xp.where(upshift, 1, 0) - xp.where(downshift, 1, 0)
        shifting = upshift | downshift
        shift_timer = xp.where(shifting, p.shift_time, xp.maximum(state.shift_timer - dt, 0.0))

        ratio = gear_ratio(gear, p)
        carrier_speed = xp.sum(p.drive_share * state.wheel_speed, axis=1)
        coupled_rpm = xp.abs(carrier_speed * ratio) * RPM_PER_RAD_S
        # The torque converter lets the engine run up to its stall speed at a standstill.
        engine_rpm = xp.maximum(coupled_rpm, p.idle_rpm + pedal * (p.launch_rpm - p.idle_rpm))
        drive = pedal * p.peak_torque * engine_torque_fraction(engine_rpm, p) * p.efficiency
        drive = xp.where(engine_rpm < p.redline_rpm, drive, 0.0)
        # Electronic speed limiter, faded over the last 1 m/s.
        drive = drive * xp.minimum(xp.maximum(p.max_speed - xp.abs(forward_speed), 0.0), 1.0)
        drive = xp.where(shift_timer > 0.0, 0.0, drive)
        # Engine drag with the throttle closed, only while the wheels turn the engine.
        drag = (1.0 - pedal) * p.engine_brake_torque * xp.minimum(engine_rpm / p.redline_rpm, 1.0)
        drag = xp.where(coupled_rpm > p.idle_rpm, drag, 0.0) * xp.sign(carrier_speed * ratio)
        shaft = drive - drag
        wheel_torque = (shaft * ratio)[:, None] * p.drive_share
        return wheel_torque, engine_rpm, gear, shift_timer

    @compiled
    def dot3(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    @compiled
    def vehicle_step(kin, road, state, controls, p, cond, dt):
        """Advance the drive state by ``dt`` and return the chassis wrench.

        ``road`` is the :class:`RoadSurfaces` that the wheels' suspension rays may hit.

        Returns ``(force (V,3), torque (V,3), new_state, telemetry)``: the force and torque
        about the centre of mass in the world frame, to apply for this physics step.
        """
        rot = kin.rotation
        ex = (rot[:, 0, 0:1], rot[:, 1, 0:1], rot[:, 2, 0:1])
        ey = (rot[:, 0, 1:2], rot[:, 1, 1:2], rot[:, 2, 1:2])
        ez = (rot[:, 0, 2:3], rot[:, 1, 2:3], rot[:, 2, 2:3])

        # Steering: rate-limited, then Ackermann.
        target = controls.steering * p.steer_max
        step = p.steer_rate * dt
        steer = state.steer + xp.minimum(xp.maximum(target - state.steer, -step), step)
        wheel_angle = ackermann(steer, p)
        # Suspension, from a ray cast down the chassis z axis from each suspension top.
        mount = [
            kin.position[:, i : i + 1] + ex[i] * p.mount_x + ey[i] * p.mount_y + ez[i] * p.mount_z
            for i in range(3)
        ]
        ray_distance, ground_normal = cast_wheel_rays(
            mount,
            [-ez[0] + 0.0 * p.mount_x, -ez[1] + 0.0 * p.mount_x, -ez[2] + 0.0 * p.mount_x],
            road,
        )
        compression = suspension_compression(ray_distance, p)
        contact = compression > 0.0
        spring = xp.minimum(xp.maximum(compression, 0.0), p.travel)
        rate = (spring - state.compression) / dt
        bump = xp.maximum(compression - p.travel, 0.0)
        load = p.stiffness * spring + p.damping * rate + p.bump_stiffness * bump
        normal = xp.where(contact, xp.maximum(load, 0.0), 0.0)

        # Road frame at each patch: the ground normal from the ray (the chassis z axis where
        # the ray found nothing), the wheel's heading laid into the road plane, and its left.
        hit = ray_distance < NO_HIT_DISTANCE
        up = [xp.where(hit, ground_normal[i], ez[i]) for i in range(3)]
        cos_a, sin_a = xp.cos(wheel_angle), xp.sin(wheel_angle)
        aim = [cos_a * ex[i] + sin_a * ey[i] for i in range(3)]
        along = dot3(aim, up)
        heading = [aim[i] - along * up[i] for i in range(3)]
        norm = xp.sqrt(dot3(heading, heading))
        heading = [heading[i] / norm for i in range(3)]
        left = [
            up[1] * heading[2] - up[2] * heading[1],
            up[2] * heading[0] - up[0] * heading[2],
            up[0] * heading[1] - up[1] * heading[0],
        ]

        # Contact patch: below the mount by the ray distance; its velocity in the wheel axes.
        drop = p.travel + p.radius - compression
        arm = [ex[i] * p.mount_x + ey[i] * p.mount_y + ez[i] * (p.mount_z - drop) for i in range(3)]
        w, v = kin.angular_velocity, kin.velocity
        patch_velocity = [
            v[:, 0:1] + w[:, 1:2] * arm[2] - w[:, 2:3] * arm[1],
            v[:, 1:2] + w[:, 2:3] * arm[0] - w[:, 0:1] * arm[2],
            v[:, 2:3] + w[:, 0:1] * arm[1] - w[:, 1:2] * arm[0],
        ]
        vx = dot3(patch_velocity, heading)
        vy = dot3(patch_velocity, left)

        # Transient slips: exact solution of sigma * ds/dt + |vx| * s = slip velocity.
        sigma = p.relaxation_length
        decay = xp.abs(vx) / sigma
        keep = xp.exp(-decay * dt)
        gain = xp.where(decay * dt > 1e-9, (1.0 - keep) / xp.maximum(decay, 1e-12), dt) / sigma
        slip_velocity = state.wheel_speed * p.radius - vx
        forward_slip = state.forward_slip * keep + slip_velocity * gain
        sideways_slip = state.sideways_slip * keep - vy * gain
        forward_slip = xp.where(
            contact, xp.clip(forward_slip, -MAX_TRANSIENT_SLIP, MAX_TRANSIENT_SLIP), 0.0
        )
        sideways_slip = xp.where(
            contact, xp.clip(sideways_slip, -MAX_TRANSIENT_SLIP, MAX_TRANSIENT_SLIP), 0.0
        )

        # Tire forces: friction curves, carcass damping, friction ellipse.
        sensitivity = 1.0 - p.load_sensitivity * (normal / p.nominal_load - 1.0)
        grip = normal * cond.grip_scale * xp.minimum(xp.maximum(sensitivity, 0.6), 1.3)
        fwd = grip * friction_curve(xp.abs(forward_slip), p.forward_curve) * xp.sign(forward_slip)
        side = grip * friction_curve(xp.abs(sideways_slip), p.sideways_curve)
        side = side * xp.sign(sideways_slip)
        carcass = p.deflection_damping * normal
        fwd = fwd + carcass * (slip_velocity - xp.abs(vx) * forward_slip)
        side = side - carcass * (vy + xp.abs(vx) * sideways_slip)
        ellipse = xp.sqrt(
            (fwd / xp.maximum(grip * p.forward_curve[:, 1:2], 1e-9)) ** 2
            + (side / xp.maximum(grip * p.sideways_curve[:, 1:2], 1e-9)) ** 2
        )
        scale = xp.where(ellipse > 1.0, 1.0 / xp.maximum(ellipse, 1e-12), 1.0)
        fwd, side = fwd * scale, side * scale

        # Kinematic slips, what a wheel-speed sensor sees: traction control, ABS and the
        # skid flag use them.
        reference_speed = xp.maximum(xp.abs(vx), SLIP_REFERENCE_SPEED)
        limit = cond.forward_slip_limit
        road_torque = p.radius * fwd
        spin_up = (vx + limit * reference_speed) / p.radius
        spin_down = (vx - limit * reference_speed) / p.radius
        rolling = p.rolling_resistance * normal * p.radius

        # Powertrain, then traction control: never more drive torque than brings the wheel
        # to the forward slip limit within this step (a dead-beat limiter, stable at any dt).
        forward_speed = v[:, 0] * ex[0][:, 0] + v[:, 1] * ex[1][:, 0] + v[:, 2] * ex[2][:, 0]
        drive, engine_rpm, gear, shift_timer = powertrain(state, controls, forward_speed, p, dt)
        inertia_rate = p.spin_inertia / dt
        forward_cap = (spin_up - state.wheel_speed) * inertia_rate + road_torque + rolling
        reverse_cap = (spin_down - state.wheel_speed) * inertia_rate + road_torque - rolling
        drive = xp.where(
            drive > 0.0,
            xp.minimum(drive, xp.maximum(forward_cap, 0.0)),
            xp.maximum(drive, xp.minimum(reverse_cap, 0.0)),
        )
        drive = xp.where(contact, drive, 0.0)

        # Brakes, with ABS the same way round: no more brake torque than lets the wheel slow
        # to the slip limit within this step. Below walking pace ABS lets the wheel lock, so
        # that the vehicle stops and holds. The hand brake is never modulated.
        free_speed = state.wheel_speed + dt * (drive - road_torque) / p.spin_inertia
        brake = controls.brake[:, None] * p.brake_torque
        rolling_wheel = xp.abs(vx) > ANTI_LOCK_MIN_SPEED
        anti_lock = xp.where(vx > 0.0, (free_speed - spin_down), (spin_up - free_speed))
        anti_lock = xp.maximum(anti_lock, 0.0) * inertia_rate
        brake = xp.where(
            rolling_wheel & (cond.anti_lock_brakes > 0.0), xp.minimum(brake, anti_lock), brake
        )
        resist = brake + controls.handbrake[:, None] * p.handbrake_torque + rolling

        # Wheel spin: the friction torques hold the wheel still unless the rest overcomes them.
        stop = dt * resist / p.spin_inertia
        wheel_speed = xp.where(
            xp.abs(free_speed) <= stop, 0.0, free_speed - xp.sign(free_speed) * stop
        )
        kinematic_forward = (wheel_speed * p.radius - vx) / reference_speed
        kinematic_sideways = vy / reference_speed

        # Chassis wrench: the road pushes along its normal and, in its plane, with the tire.
        wheel_force = [normal * up[i] + fwd * heading[i] + side * left[i] for i in range(3)]
        drag = -0.5 * cond.air_density * p.drag_area * xp.sqrt(xp.sum(v * v, axis=1))
        force = xp.stack(
            (
                xp.sum(wheel_force[0], axis=1) + drag * v[:, 0],
                xp.sum(wheel_force[1], axis=1) + drag * v[:, 1],
                xp.sum(wheel_force[2], axis=1) + drag * v[:, 2],
            ),
            axis=-1,
        )
        torque = xp.stack(
            (
                xp.sum(arm[1] * wheel_force[2] - arm[2] * wheel_force[1], axis=1),
                xp.sum(arm[2] * wheel_force[0] - arm[0] * wheel_force[2], axis=1),
                xp.sum(arm[0] * wheel_force[1] - arm[1] * wheel_force[0], axis=1),
            ),
            axis=-1,
        )

        skid = contact & (
            (xp.abs(kinematic_forward) > cond.forward_slip_limit)
            | (xp.abs(kinematic_sideways) > cond.sideway_slip_limit)
        )
        new_state = DriveState(
            wheel_speed, forward_slip, sideways_slip, spring, steer, gear, shift_timer
        )
        telemetry = Telemetry(
            normal,
            fwd,
            side,
            wheel_angle,
            drive,
            engine_rpm,
            kinematic_forward,
            kinematic_sideways,
            contact,
            skid,
        )
        return force, torque, new_state, telemetry

    return friction_curve, cast_wheel_rays, suspension_compression, vehicle_step
