"""The traffic rules, written once against an array namespace: both backends run this code.

:func:`make_traffic_kernels` builds, for an ``xp`` with numpy's names, the element kernels
of the basic planner and its controllers:

- car following: the Intelligent Driver Model, or for the realistic drivers the improved
  IDM (IIDM), and the share of its braking term that the leader causes (the "car follow"
  test);
- lane changes: MOBIL's incentive and gap acceptance, the duration within the kinematic
  limits and its variation from one manoeuvre to the next, the quintic lateral profile and
  the clock that slows it at low speed;
- lane keeping: the driver's drift about their own line in the lane;
- control: a PID with a clamped integral, the preview steering with the path's curvature
  fed forward, the speed reference that integrates the plan, and the inverted longitudinal
  model (pedals for an acceleration in the gear the gearbox settles in, and the
  acceleration full throttle gives).

As with the vehicle's force kernels (:func:`maya_mj.vehicle.dynamics.make_vehicle_step`),
every kernel works on scalars and has no branch on its values: the CPU backend compiles
them with numba over :mod:`maya_mj.vehicle.scalar_math` (:data:`CPU`), and the MJX backend
maps them over a world's vehicles with ``jax.vmap`` (or applies them to arrays directly,
where they are elementwise). ``tests/test_traffic_kernels.py`` runs both on the same
situations and holds them to 1e-9.

Treiber, Hennecke and Helbing, "Congested traffic states in empirical observations and
microscopic simulations", Phys. Rev. E 62 (2000); Treiber and Kesting, "Traffic Flow
Dynamics", Springer 2013, section 11.3.7 (the IIDM); Kesting, Treiber and Helbing, "General
lane-changing model MOBIL for car-following models", TRR 1999 (2007).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType, SimpleNamespace

from maya_mj.traffic.intents import Intent

FREE_ROAD = 1e9  # m: a gap this long or longer (math.inf included) is a free road
MIN_PACE_SPEED = 3.0  # m/s
FULL_PACE_SPEED = 8.0  # m/s: below this (or a change's start speed) its clock slows
ENVELOPE_STEP = 0.5  # m/s between the rows of the full-throttle force table
# The intents' values (DESIGN.md's table) as the kernels' plain integers: an IntEnum is no
# type that numba or JAX computes with.
INTENT_LANE_KEEP, INTENT_CHANGE_RIGHT = int(Intent.LANE_KEEP), int(Intent.CHANGE_LANE_RIGHT)
INTENT_CHANGE_LEFT, INTENT_DECELERATE = int(Intent.CHANGE_LANE_LEFT), int(Intent.DECELERATE)
INTENT_ACCELERATE, INTENT_CAR_FOLLOW = int(Intent.ACCELERATE), int(Intent.CAR_FOLLOW)
INTENT_STOP = int(Intent.STOP)


def make_traffic_kernels(xp: ModuleType, jit: Callable[[Callable], Callable] | None = None):
    """The traffic kernels for ``xp`` (``jax.numpy``, or :mod:`~maya_mj.vehicle.scalar_math`
    under numba, whose ``jit`` compiles each as it is defined so that they can call each
    other in nopython mode). Returns a namespace of the functions."""
    compiled = jit or (lambda fn: fn)

    # -- car following ------------------------------------------------------------------
    @compiled
    def idm_interaction(speed, gap, leader_speed, accel, decel, time_headway, min_gap):
        """How much of IDM's braking term the leader ``gap`` m ahead (bumper to bumper)
        causes: 0 on a free road, 1 and beyond when it governs."""
        closing = speed * (speed - leader_speed) / (2.0 * xp.sqrt(accel * decel))
        wanted = min_gap + xp.maximum(0.0, speed * time_headway + closing)
        ratio = wanted / xp.maximum(gap, 0.1)
        return xp.where(gap >= FREE_ROAD, 0.0, ratio * ratio)

    @compiled
    def idm(speed, desired, gap, leader_speed, accel, decel, time_headway, min_gap, improved):
        """IDM's acceleration toward ``desired`` behind a leader ``gap`` m ahead moving at
        ``leader_speed``; with ``improved`` (1.0) the improved IDM's (IIDM).

        Plain IDM adds its free-road and its braking terms, so a follower whose leader
        drives near the follower's own desired speed hangs far back: its equilibrium gap
        ``s* / sqrt(1 - (v/v0)^4)`` grows without bound as ``v`` nears ``v0``. Real drivers
        close up to their time headway whatever their own desired speed (the recordings'
        followers hold 1-3.5 s). The IIDM (Treiber and Kesting, "Traffic Flow Dynamics",
        2013, 11.3.7) keeps the equilibrium gap at ``s*`` below the desired speed, and above
        it brakes gently toward it (``-decel (1 - (v0/v)^(4 accel/decel))``) where plain
        IDM's free term is cut at ``-decel`` (a lower limit ahead: comfortable braking, not
        minus infinity)."""
        v0 = xp.maximum(desired, 0.1)
        share = idm_interaction(speed, gap, leader_speed, accel, decel, time_headway, min_gap)
        free = 1.0 - (xp.maximum(speed, 0.0) / v0) ** 4
        plain = accel * (xp.where(desired < speed, xp.maximum(free, -decel / accel), free) - share)
        # The IIDM: z = s*/s is sqrt(share); below v0 and short of s* (z < 1), the free
        # acceleration fades as z^(2 a / a_free), so the follower closes to s* and holds it.
        z = xp.sqrt(share)
        free_below = accel * free
        # (z capped at 1, where the branch is not taken, so its power cannot overflow)
        fading = 1.0 - xp.minimum(z, 1.0) ** (2.0 * accel / xp.maximum(free_below, 1e-9))
        below = xp.where(z >= 1.0, accel * (1.0 - share), free_below * fading)
        free_above = -decel * (1.0 - (v0 / xp.maximum(speed, 0.1)) ** (4.0 * accel / decel))
        above = free_above + xp.where(z >= 1.0, accel * (1.0 - share), 0.0)
        iidm = xp.where(speed <= v0, below, above)
        return xp.where(improved > 0.5, iidm, plain)

    @compiled
    def speed_plan(
        speed, desired, leader_gap, leader_speed, stop, stop_gap,
        accel, decel, time_headway, min_gap, improved, max_decel, capability,
    ):  # fmt: skip
        """(free, follow, stopping, planned, hold): IDM's free-road term, its term behind the
        leader (``leader_gap`` :data:`FREE_ROAD` where there is none: then the free one), its
        term for a ``stop`` line or lane end ``stop_gap`` m ahead (a standing leader), and
        the plan, the least of the three within the hardest braking allowed and what full
        throttle gives at ``speed`` (``capability``: a plan the vehicle cannot follow would
        carry an ``accelerate`` label that its motion does not show). A vehicle standing at
        its stop (``hold``) plans no more than 0."""
        free = idm(speed, desired, FREE_ROAD, 0.0, accel, decel, time_headway, min_gap, improved)
        follow = idm(
            speed, desired, leader_gap, leader_speed, accel, decel, time_headway, min_gap,
            improved,
        )  # fmt: skip
        at_stop = idm(
            speed, desired, xp.maximum(stop_gap, 0.0), 0.0, accel, decel, time_headway,
            min_gap, improved,
        )  # fmt: skip
        stopping = xp.where(stop, at_stop, free)
        least = xp.minimum(xp.minimum(free, follow), stopping)
        planned = xp.minimum(xp.maximum(least, -max_decel), capability)
        hold = stop & (stop_gap < 3.0) & (speed < 0.5)
        return free, follow, stopping, xp.where(hold, xp.minimum(planned, 0.0), planned), hold

    @compiled
    def intent_label(
        intent, since, t, changing, change_intent, stop, hold, stop_gap,
        free, follow, stopping, speed, desired, planned, leader_gap, leader_speed,
        accel, decel, time_headway, min_gap,
        min_intent_time, stop_decel, follow_enter, follow_exit, change_accel, change_exit,
    ):  # fmt: skip
        """The intent (an :class:`~maya_mj.traffic.intents.Intent` value) that a plan shows:
        the term that governs it, held ``min_intent_time`` so that it names a manoeuvre, not
        a flicker of the car-following term. ``intent`` and ``since`` are the last label and
        when it began; ``changing`` a lane change under way that counts (not one to be given
        up, nor the way back: lane keeping to the labels, as to a recording's, which need a
        crossing), ``change_intent`` its label. The rest are :func:`speed_plan`'s inputs and
        outputs, and the label rules' thresholds (``PlannerConfig``)."""
        # A lane change's label is not held past its end.
        was_kept = (intent != INTENT_CHANGE_LEFT) & (intent != INTENT_CHANGE_RIGHT)
        held = (t - since < min_intent_time) & was_kept
        # A stop ahead that needs braking, or holds the vehicle at it.
        braking = speed * speed / (2.0 * xp.maximum(stop_gap, 0.5)) > stop_decel
        stopping_rule = stop & (hold | (stopping < xp.minimum(free, follow) - 0.3) & braking)
        share = idm_interaction(
            speed, leader_gap, leader_speed, accel, decel, time_headway, min_gap
        )
        threshold = xp.where(intent == INTENT_CAR_FOLLOW, follow_exit, follow_enter)
        following = (leader_gap < FREE_ROAD) & (share > threshold) & (follow <= free)
        # A clear change of speed toward a new target, with hysteresis.
        speeding_up = planned > xp.where(intent == INTENT_ACCELERATE, change_exit, change_accel)
        slowing = planned < -xp.where(intent == INTENT_DECELERATE, change_exit, change_accel)
        rule = xp.where(
            following,
            INTENT_CAR_FOLLOW,
            xp.where(
                (desired - speed > 1.0) & speeding_up,
                INTENT_ACCELERATE,
                xp.where((speed - desired > 0.5) & slowing, INTENT_DECELERATE, INTENT_LANE_KEEP),
            ),
        )
        kept = xp.where(held & (intent != INTENT_STOP), intent, rule)
        return xp.where(changing, change_intent, xp.where(stopping_rule, INTENT_STOP, kept))

    @compiled
    def spawn_speed(cruise, gap, leader_speed, min_gap, time_headway, comfort_decel):
        """The speed a vehicle enters the road at: its ``cruise``, but no faster than the
        gap to the vehicle ahead lets it flow (``gap`` = ``min_gap`` + ``time_headway`` s of
        it: the IDM's equilibrium), nor than it could brake to the leader's speed in that
        gap at its ``comfort_decel`` (``leader_speed`` inf: none). Dense traffic starts as
        it would flow, not at the cruise speed a few metres behind a slower bumper."""
        room = xp.maximum(gap - min_gap, 0.0)
        settled = xp.minimum(
            room / time_headway, leader_speed + xp.sqrt(2.0 * comfort_decel * room)
        )
        return xp.minimum(cruise, settled)

    # -- lane changes -------------------------------------------------------------------
    @compiled
    def keep_right_bias(direction, speed, bias, symmetric_below):
        """The extra MOBIL incentive a change to the left (``direction`` 1) needs, and a
        change to the right (-1) is given: ``bias`` at ``symmetric_below`` m/s and over,
        none below, where congested traffic overtakes on either side (the StVO's §7(2),
        Treiber and Kesting's symmetric MOBIL for congestion)."""
        keeps_right = xp.where(speed >= symmetric_below, bias, 0.0)
        return xp.where(direction > 0, keeps_right, -keeps_right)

    @compiled
    def gap_accepted(gap, min_gap, time_gap, speed):
        """A gap to a new neighbour is long enough: ``min_gap`` plus ``time_gap`` s at the
        speed of whoever closes it."""
        return gap >= min_gap + time_gap * speed

    @compiled
    def mobil_incentive(new_accel, current_accel, politeness, follower_after):
        """MOBIL's gain of a change: the driver's own, less ``politeness`` times what the
        new follower would have to brake (its gains do not count)."""
        return new_accel - current_accel + politeness * xp.minimum(follower_after, 0.0)

    @compiled
    def lane_change_duration(nominal, width, max_speed, max_accel, min_time, max_time):
        """The driver's ``nominal`` duration, lengthened to keep the quintic over
        ``width`` m within the lateral limits (its peak speed is 1.875 w/T and its peak
        acceleration 5.77 w/T²) and the bounds."""
        needed = xp.maximum(
            xp.maximum(nominal, 1.875 * width / max_speed),
            xp.maximum(xp.sqrt(5.77 * width / max_accel), min_time),
        )
        return xp.minimum(needed, max_time)

    @compiled
    def lane_change_pace(speed, start_speed):
        """The share of real time a change's profile runs at: all of it at 8 m/s or more
        (or the speed the change began at, if slower), proportionally less below, so that
        a merge begun from a standstill moves across as the vehicle rolls."""
        pace = xp.minimum(xp.maximum(start_speed, MIN_PACE_SPEED), FULL_PACE_SPEED)
        return xp.minimum(1.0, xp.maximum(speed, 0.0) / pace)

    @compiled
    def lane_change_nominal(duration, draw, jitter):
        """A driver's usual ``duration``, varied by ±``jitter`` of it for this manoeuvre
        (``draw`` uniform in [-1, 1]): nobody changes lanes the same way twice."""
        return duration * (1.0 + draw * jitter)

    @compiled
    def wander(offset, line, spread, noise, dt, time_constant, lane_width, vehicle_width, margin):
        """A lane keeper's drift off the lane's centre one tick on: an Ornstein-Uhlenbeck
        process of std ``spread`` about the driver's ``line`` (``noise`` standard normal),
        held inside the markings (the car's side ``margin`` m from them): past them lie the
        next lane's traffic, or the oncoming."""
        pulled = offset + (line - offset) * dt / time_constant
        moved = pulled + spread * xp.sqrt(2.0 * dt / time_constant) * noise
        room = xp.maximum(0.5 * (lane_width - vehicle_width) - margin, 0.0)
        return xp.minimum(xp.maximum(moved, -room), room)

    @compiled
    def quintic(u):
        """0 → 1 with zero slope and curvature at both ends: the lateral profile."""
        u = xp.minimum(xp.maximum(u, 0.0), 1.0)
        return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)

    @compiled
    def quintic_curvature(u):
        """The profile's second derivative in ``u`` (0 outside the change)."""
        inside = (u > 0.0) & (u < 1.0)
        return xp.where(inside, 60.0 * u - 180.0 * u * u + 120.0 * u * u * u, 0.0)

    # -- control ------------------------------------------------------------------------
    @compiled
    def pid_on(error, watched, integral, previous, has_previous, dt, kp, ki, kd, limit,
               integrate):  # fmt: skip
        """(output, integral) of a PID with its integral clamped to ±``limit`` (anti
        wind-up), held where ``integrate`` is false, and the derivative on ``watched`` (the
        error, or the part of it that the loop should damp; ``previous`` its last value; 0
        on the first call, ``has_previous`` false)."""
        summed = xp.minimum(xp.maximum(integral + error * dt, -limit), limit)
        integral = xp.where(integrate, summed, integral)
        rate = xp.where(has_previous, (watched - previous) / dt, 0.0)
        return kp * error + ki * integral + kd * rate, integral

    @compiled
    def pid(error, integral, previous, has_previous, dt, kp, ki, kd, limit, integrate):
        """:func:`pid_on` with the derivative on the error itself."""
        return pid_on(error, error, integral, previous, has_previous, dt, kp, ki, kd, limit,
                      integrate)  # fmt: skip

    @compiled
    def steering(
        cross_track, drift, curvature, preview, integral, previous, has_previous, integrate,
        dt, kp, ki, kd, limit, wheelbase, max_steer, understeer, speed,
    ):  # fmt: skip
        """(steering in [-1, 1], the PID's integral, what its derivative acts on) for a
        ``cross_track`` error (m, > 0 when the path lies left) at ``preview`` m and the
        path's ``curvature``, of which ``drift`` m is the lane keeper's own drift off the
        lane's centre.

        The derivative acts on the error less the drift: a driver's drift is a random walk
        whose rate is noise at the tick's frequency, and differentiated it threw a truck's
        wheel from lock to lock each tick at town speeds (in the realistic town 22 % of its
        lane-keeping ticks at 3-10 m/s were at full lock, its heading swinging ±15°).

        The PID's output is a curvature: with ``kp = 1`` its proportional term is pure
        pursuit's 2 e / L², which keeps the loop gain the same at every speed. On a curve
        the heading ray misses the path by L²κ/2 even on it; that part is the feed-forward's
        job, not an error. Without ``integrate`` (during a lane change) the integral is held: it
        trims steady biases, and winding it up on the S-bend's lag would throw the vehicle
        past the new lane's centre. The path's curvature is fed forward with the vehicle's
        ``understeer`` gradient (rad per m/s²) at ``speed`` too, as a driver who knows the
        car steers into a bend; the correction is not: at the loop's frequencies the front
        grips before the understeer builds, and the doubled gain would weave.
        """
        error = cross_track - 0.5 * preview * preview * curvature
        steady = error - drift  # the error itself where there is no drift, to the bit
        out, integral = pid_on(
            error, steady, integral, previous, has_previous, dt, kp, ki, kd, limit, integrate
        )
        commanded = curvature + out * 2.0 / (preview * preview)
        angle = xp.arctan(wheelbase * commanded) + understeer * speed * speed * curvature
        return xp.minimum(xp.maximum(angle / max_steer, -1.0), 1.0), integral, steady

    @compiled
    def speed_reference(reference, has_reference, planned_accel, speed, dt, window):
        """The reference speed, integrating the planned acceleration and kept within
        ``window`` m/s of the actual speed: a plan the vehicle cannot follow (a truck on full
        throttle) must not wind up a debt it later repays with a lurch."""
        start = xp.where(has_reference, reference, speed)
        ahead = xp.maximum(start + planned_accel * dt, 0.0)
        return xp.minimum(xp.maximum(ahead, speed - window), speed + window)

    # -- the inverted longitudinal model -------------------------------------------------
    @compiled
    def resistance(speed, drag, rolling):
        """N of air drag and rolling resistance at ``speed``."""
        return drag * speed * speed + xp.where(speed > 0.1, rolling, 0.0)

    @compiled
    def engine_rpm(speed, ratio, radius):
        return xp.abs(speed) / radius * ratio * 60.0 / (2.0 * math.pi)

    @compiled
    def full_throttle_force(
        speed, ratio, radius, peak_drive, curve_rpm, curve_fraction, launch_rpm, redline_rpm
    ):
        """N at the contact patches at full throttle with overall ``ratio`` (0 past the
        redline); the torque curve is linear between its points and flat beyond them."""
        rpm = xp.maximum(engine_rpm(speed, ratio, radius), launch_rpm)
        fraction = curve_fraction[0]
        for k in range(1, curve_rpm.shape[0]):
            lo, hi = curve_rpm[k - 1], curve_rpm[k]
            w = xp.minimum(xp.maximum((rpm - lo) / (hi - lo), 0.0), 1.0)
            segment = curve_fraction[k - 1] + w * (curve_fraction[k] - curve_fraction[k - 1])
            fraction = xp.where(rpm >= lo, segment, fraction)
        force = peak_drive * fraction * ratio / radius
        return xp.where(rpm >= redline_rpm, 0.0, force)

    @compiled
    def max_accel(speed, best_force, max_speed, mass, drag, rolling):
        """m/s² that full throttle gives at ``speed`` on the level after the kick-down to
        the best gear (``best_force`` every ENVELOPE_STEP m/s), 0 near the limiter."""
        x = xp.maximum(speed, 0.0) / ENVELOPE_STEP
        k = xp.int32(xp.minimum(xp.floor(x), best_force.shape[0] - 2))
        best = best_force[k] + (x - k) * (best_force[k + 1] - best_force[k])
        accel = xp.maximum(best - resistance(speed, drag, rolling), 0.0) / mass
        return xp.where(speed >= max_speed - 1.0, 0.0, accel)

    @compiled
    def pedals(
        accel, speed, mass, radius, ratios, peak_drive, curve_rpm, curve_fraction,
        launch_rpm, redline_rpm, upshift, downshift, brake_force, drag, rolling,
    ):  # fmt: skip
        """(throttle, brake) in [0, 1] that give ``accel`` (m/s²) at ``speed``.

        The force balance m a + drag + rolling resistance, in the gear the gearbox settles
        in: the shift points depend on the throttle, so a throttle computed for the
        engaged gear would make it hunt (a downshift lowers the throttle needed, which
        brings on an upshift, which raises it again). It is the throttle of the highest
        gear that holds at that throttle; full throttle if none can give the force.
        """
        force = mass * accel + resistance(xp.maximum(speed, 0.0), drag, rolling)
        top = ratios.shape[0]
        throttle = 1.0
        for g in range(top):
            full = full_throttle_force(
                speed, ratios[g], radius, peak_drive, curve_rpm, curve_fraction,
                launch_rpm, redline_rpm,
            )  # fmt: skip
            part = force / xp.maximum(full, 1e-9)
            shift = part * part
            rpm = engine_rpm(speed, ratios[g], radius)
            holds = ((g == top - 1) | (rpm <= upshift[0] + (upshift[1] - upshift[0]) * shift)) & (
                (g == 0) | (rpm >= downshift[0] + (downshift[1] - downshift[0]) * shift)
            )
            throttle = xp.where((full > force) & holds, part, throttle)
        brake = xp.minimum(-force / brake_force, 1.0)
        negative = force < 0.0
        return xp.where(negative, 0.0, throttle), xp.where(negative, brake, 0.0)

    return SimpleNamespace(
        idm_interaction=idm_interaction,
        idm=idm,
        spawn_speed=spawn_speed,
        keep_right_bias=keep_right_bias,
        gap_accepted=gap_accepted,
        mobil_incentive=mobil_incentive,
        lane_change_duration=lane_change_duration,
        lane_change_nominal=lane_change_nominal,
        wander=wander,
        lane_change_pace=lane_change_pace,
        quintic=quintic,
        quintic_curvature=quintic_curvature,
        pid=pid,
        steering=steering,
        speed_reference=speed_reference,
        resistance=resistance,
        engine_rpm=engine_rpm,
        full_throttle_force=full_throttle_force,
        max_accel=max_accel,
        pedals=pedals,
        speed_plan=speed_plan,
        intent_label=intent_label,
    )


def _cpu_kernels():
    import numba

    from maya_mj.numba_cache import cached_by_sources
    from maya_mj.vehicle import scalar_math

    def compile_cached(function):
        """numba's cached compile, under a name that is the same in every process.

        A kernel that calls another holds that one's dispatcher in its closure, and numba
        keys a closure's cache entry by a pickle of its cells, which holds the dispatcher's
        random per-process UUID: every process missed the cache, compiled such a kernel
        anew (0.6 s for ``idm``) and added an entry (hundreds of them). The UUID named after
        the kernel makes the key the same from one process to the next."""
        dispatcher = numba.njit(cache=True)(function)
        dispatcher._set_uuid(f"maya_mj.traffic.kernels.CPU.{function.__name__}")
        return dispatcher

    # Built from this file and the scalar maths: a cache folder per digest of the two.
    with cached_by_sources(__file__, scalar_math.__file__):
        return make_traffic_kernels(scalar_math, jit=compile_cached)


CPU = _cpu_kernels()  # the CPU backend's kernels, compiled by numba on first call
