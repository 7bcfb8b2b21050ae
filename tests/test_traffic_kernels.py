"""One traffic logic: the CPU backend (numba) and the MJX backend (JAX) run the same
kernels, and on the same situations they agree to 1e-9."""

from __future__ import annotations

import math

import numpy as np
import pytest

jax = pytest.importorskip("jax")

import jax.numpy as jnp  # noqa: E402

from maya_mj.backends.mjx import configure_jax, traffic  # noqa: E402
from maya_mj.traffic.control import LongitudinalModel, VehicleController, default_control  # noqa: E402
from maya_mj.traffic.drivers import DriverConfig, profile_from_draws  # noqa: E402
from maya_mj.traffic.idm import idm_acceleration  # noqa: E402
from maya_mj.traffic.kernels import CPU  # noqa: E402
from maya_mj.vehicle import scalar_math  # noqa: E402
from maya_mj.vehicle.params import VEHICLE_TYPES, load_vehicle  # noqa: E402

configure_jax()
N = 400
TOLERANCE = dict(rtol=1e-9, atol=1e-9)


@pytest.fixture(scope="module")
def situations() -> dict[str, np.ndarray]:
    """Drivers of every kind in free, following, closing, stopped and jammed traffic."""
    rng = np.random.default_rng(7)
    drivers = profile_from_draws(
        rng.beta(2, 2, N), rng.random(N), rng.uniform(0.1, 0.6, N), DriverConfig()
    )
    gap = np.where(rng.random(N) < 0.2, math.inf, rng.uniform(0.0, 150.0, N))
    return {
        **drivers,
        "speed": np.where(rng.random(N) < 0.1, 0.0, rng.uniform(-0.5, 40.0, N)),
        "desired": rng.uniform(0.0, 40.0, N),
        "gap": gap,
        "leader_speed": rng.uniform(0.0, 40.0, N),
        "after": rng.uniform(-6.0, 2.0, N),
        "width": rng.uniform(2.5, 4.0, N),
        "u": rng.uniform(-0.2, 1.2, N),
        "start_speed": rng.uniform(0.0, 30.0, N),
        "accel": rng.uniform(-9.0, 4.0, N),
        "improved_idm": (rng.random(N) < 0.5).astype(float),  # half follow by the IIDM
    }


def _cpu(kernel, *columns) -> np.ndarray:
    return np.array([kernel(*(float(c[i]) for c in columns)) for i in range(N)])


def test_car_following_and_the_lane_change_rules_agree(situations):
    s = situations
    driver = [s[k] for k in ("comfort_accel", "comfort_decel", "time_headway", "min_gap")]
    gap = np.where(np.isinf(s["gap"]), traffic.BIG, s["gap"])
    for name, columns, jax_columns in (
        (
            "idm",
            [s["speed"], s["desired"], s["gap"], s["leader_speed"], *driver, s["improved_idm"]],
            None,
        ),
        ("idm_interaction", [s["speed"], s["gap"], s["leader_speed"], *driver], None),
        ("mobil_incentive", [s["accel"], s["desired"] * 0.1, s["politeness"], s["after"]], None),
        ("lane_change_pace", [s["speed"], s["start_speed"]], None),
        ("quintic", [s["u"]], None),
        ("quintic_curvature", [s["u"]], None),
    ):
        cpu = _cpu(getattr(CPU, name), *columns)
        on_jax = np.asarray(getattr(traffic.K, name)(*map(jnp.asarray, jax_columns or columns)))
        np.testing.assert_allclose(on_jax, cpu, **TOLERANCE, err_msg=name)
    # The backends' own entry points: a free road is inf on the CPU, BIG on MJX.
    profile = traffic.Drivers(
        **{k: jnp.asarray(s.get(k, np.zeros(N))) for k in traffic.Drivers._fields}
    )
    cpu_idm = np.array(
        [
            idm_acceleration(
                _driver(s, i), s["speed"][i], s["desired"][i], s["gap"][i], s["leader_speed"][i]
            )
            for i in range(N)
        ]
    )
    mjx_idm = traffic.idm(
        profile,
        jnp.asarray(s["speed"]),
        jnp.asarray(s["desired"]),
        jnp.asarray(gap),
        jnp.asarray(s["leader_speed"]),
    )
    np.testing.assert_allclose(np.asarray(mjx_idm), cpu_idm, **TOLERANCE)
    assert (cpu_idm[np.isinf(s["gap"])] > -np.inf).all() and np.isfinite(cpu_idm).all()


def _equilibrium_gap(speed: float, desired: float, improved: float) -> float:
    """The gap (bumper to bumper) at which a follower at ``speed`` behind a leader at the
    same speed neither speeds up nor slows down."""
    terms = (1.5, 2.5, 1.2, 2.0, improved)  # accel, decel, T, s0
    low, high = 0.5, 1e5
    for _ in range(200):  # the acceleration grows with the gap: bisect its root
        mid = 0.5 * (low + high)
        low, high = (mid, high) if CPU.idm(speed, desired, mid, speed, *terms) < 0 else (low, mid)
    return 0.5 * (low + high)


@pytest.mark.parametrize("share_of_desired", [0.5, 0.9, 0.97, 0.995])
def test_the_iidm_holds_the_time_headway_up_to_the_desired_speed(share_of_desired):
    """Plain IDM's follower hangs back behind a leader near its own desired speed (the
    equilibrium gap s*/sqrt(1 - (v/v0)^4) grows without bound); the IIDM's holds s* =
    s0 + v T at every speed below the desired one (Treiber and Kesting 2013, 11.3.7)."""
    desired = 20.0
    speed = share_of_desired * desired
    wanted = 2.0 + speed * 1.2
    plain, improved = (_equilibrium_gap(speed, desired, flag) for flag in (0.0, 1.0))
    assert improved == pytest.approx(wanted, rel=1e-6)
    assert plain == pytest.approx(wanted / math.sqrt(1.0 - share_of_desired**4), rel=1e-6)


def test_the_iidm_above_the_desired_speed_brakes_gently_toward_it():
    """Above v0 on a free road the IIDM brakes at -decel (1 - (v0/v)^(4 a/decel)): gently
    near v0, never harder than the comfortable decel; plain IDM's term is cut at -decel."""
    terms = (1.5, 2.5, 1.2, 2.0)
    near, far = (CPU.idm(v, 20.0, math.inf, 0.0, *terms, 1.0) for v in (20.2, 40.0))
    assert -0.1 < near < 0.0 and -2.5 < far < near
    assert far == pytest.approx(-2.5 * (1.0 - 0.5 ** (4 * 1.5 / 2.5)))
    assert CPU.idm(40.0, 20.0, math.inf, 0.0, *terms, 0.0) == pytest.approx(-2.5)
    # Below v0 with a leader far off, both are IDM's free-road acceleration.
    for flag in (0.0, 1.0):
        assert CPU.idm(10.0, 20.0, math.inf, 0.0, *terms, flag) == pytest.approx(1.5 * 15 / 16)


def test_the_speed_plan_and_its_intent_label_agree(situations):
    """The plan and the label, written once, on both backends: the terms, the plan and the
    hold to 1e-9, the label exactly, every intent among the labels."""
    s = situations
    rng = np.random.default_rng(11)
    driver = [s[k] for k in ("comfort_accel", "comfort_decel", "time_headway", "min_gap")]
    gap = np.where(np.isinf(s["gap"]), traffic.BIG, s["gap"])
    stop = rng.random(N) < 0.4
    stop_gap = np.where(stop, rng.uniform(-2.0, 60.0, N), traffic.BIG)
    speed = np.maximum(s["speed"], 0.0)
    capability = rng.uniform(0.5, 4.0, N)
    plan_in = [speed, s["desired"], gap, s["leader_speed"], stop, stop_gap, *driver,
               s["improved_idm"], np.full(N, 7.0), capability]  # fmt: skip
    cpu_plan = [CPU.speed_plan(*(c[i].item() for c in plan_in)) for i in range(N)]
    jax_plan = traffic.K.speed_plan(*map(jnp.asarray, plan_in))
    for k, name in enumerate(("free", "follow", "stopping", "planned", "hold")):
        column = np.array([row[k] for row in cpu_plan])
        np.testing.assert_allclose(np.asarray(jax_plan[k]), column, **TOLERANCE, err_msg=name)
    hold = np.array([row[4] for row in cpu_plan])
    assert hold.any() and not hold.all()
    free, follow, stopping, planned = (np.array([row[k] for row in cpu_plan]) for k in range(4))
    intent = rng.integers(0, 7, N)
    label_in = [
        intent, rng.uniform(0.0, 3.0, N), np.full(N, 3.0), rng.random(N) < 0.15,
        np.where(rng.random(N) < 0.5, 1, 2), stop, hold, stop_gap, free, follow, stopping,
        speed, s["desired"], planned, gap, s["leader_speed"], *driver,
        *(np.full(N, v) for v in (1.0, 0.6, 0.35, 0.15, 1.0, 0.5)),
    ]  # fmt: skip
    cpu_label = np.array([CPU.intent_label(*(c[i].item() for c in label_in)) for i in range(N)])
    jax_label = np.asarray(traffic.K.intent_label(*map(jnp.asarray, label_in)))
    np.testing.assert_array_equal(jax_label, cpu_label)
    assert set(cpu_label.tolist()) == set(range(7))


def test_gap_acceptance_and_the_duration_agree_exactly(situations):
    s = situations
    columns = [s["gap"], s["min_gap"], np.full(N, 1.2), s["speed"]]
    cpu = np.array([CPU.gap_accepted(*(float(c[i]) for c in columns)) for i in range(N)])
    assert cpu.any() and not cpu.all()
    np.testing.assert_array_equal(
        np.asarray(traffic.K.gap_accepted(*map(jnp.asarray, columns))), cpu
    )
    limits = (2.2, 1.3, 3.0, 6.0)
    cpu = np.array(
        [
            CPU.lane_change_duration(
                float(s["lane_change_duration"][i]), float(s["width"][i]), *limits
            )
            for i in range(N)
        ]
    )
    on_jax = traffic.K.lane_change_duration(
        jnp.asarray(s["lane_change_duration"]), jnp.asarray(s["width"]), *limits
    )
    np.testing.assert_allclose(np.asarray(on_jax), cpu, **TOLERANCE)
    assert cpu.min() >= 3.0 and cpu.max() <= 6.0


def test_the_spawn_speed_and_the_keep_right_bias_agree_exactly(situations):
    """A new vehicle enters no faster than its gap's IDM equilibrium (cruise where the gap
    is long, standing where it is shorter than the standstill gap); the keep-right bias
    asks more of a change to the left and less of one to the right at speed, and nothing of
    either in congested traffic."""
    s = situations
    cruise = np.abs(s["desired"])
    leader = np.where(np.isinf(s["gap"]), math.inf, s["leader_speed"])
    columns = [cruise, s["gap"], leader, s["min_gap"], s["time_headway"], s["comfort_decel"]]
    cpu = np.array([CPU.spawn_speed(*(float(c[i]) for c in columns)) for i in range(N)])
    np.testing.assert_allclose(
        np.asarray(traffic.K.spawn_speed(*map(jnp.asarray, columns))), cpu, **TOLERANCE
    )
    room = np.maximum(s["gap"] - s["min_gap"], 0.0)
    flowing = room / s["time_headway"]
    braking = leader + np.sqrt(2.0 * s["comfort_decel"] * room)
    np.testing.assert_allclose(cpu, np.minimum(cruise, np.minimum(flowing, braking)))
    assert (cpu == cruise).any() and (cpu == 0.0).any()
    assert ((cpu < cruise) & (flowing < braking)).any() and (
        (cpu < cruise) & (braking < flowing)
    ).any()
    direction = np.where(np.arange(N) % 2 == 0, 1, -1)
    speed = np.abs(s["speed"])
    columns = [direction, speed, np.full(N, 0.15), np.full(N, 16.7)]
    cpu = np.array([CPU.keep_right_bias(*(c[i].item() for c in columns)) for i in range(N)])
    np.testing.assert_array_equal(
        np.asarray(traffic.K.keep_right_bias(*map(jnp.asarray, columns))), cpu
    )
    fast = speed >= 16.7
    np.testing.assert_array_equal(cpu, np.where(fast, 0.15 * direction, 0.0))
    assert fast.any() and not fast.all()


def test_a_lane_keeper_s_drift_does_not_throw_the_wheel_from_lock_to_lock():
    """A truck at 6 m/s on its lane's centre, its driver drifting as the realistic ones do
    (the Ornstein-Uhlenbeck drift of 0.5 m over 10 s, 5 cm a tick, in a 3.6 m lane): the
    wheel follows the drift without chatter. Differentiated with the error, the drift's
    noise saturated it."""
    truck = VehicleController(default_control(), load_vehicle("truck"))
    g, dt, speed = truck.cfg.steer, 0.05, 6.0
    drift, offset = [], 0.0
    for noise in np.random.default_rng(0).normal(size=400):
        offset = CPU.wander(offset, 0.0, 0.5, noise, dt, 10.0, 3.6, 2.5, 0.1)
        drift.append(offset)

    def steer_of(derivative_sees_drift: bool) -> np.ndarray:
        integral = previous = 0.0
        out = []
        for k, offset in enumerate(drift):
            steer, integral, previous = CPU.steering(
                offset, 0.0 if derivative_sees_drift else offset, 0.0,
                truck.preview_distance(speed), integral, previous, k > 0, True, dt, g.kp, g.ki,
                g.kd, g.integral_limit, truck.wheelbase, truck.max_steer, truck.understeer,
                speed,
            )  # fmt: skip
            out.append(steer)
        return np.array(out)

    calm, chattering = steer_of(False), steer_of(True)
    jumps = np.abs(np.diff(calm))  # of the wheel's range a tick (2 is lock to lock)
    assert np.median(jumps) < 0.1 and np.percentile(jumps, 99) < 0.25
    assert np.abs(calm).max() < 0.9
    # The old derivative, for contrast: a median jump of 0.7, a third of the ticks at lock.
    assert np.median(np.abs(np.diff(chattering))) > 0.5
    assert np.mean(np.abs(chattering) >= 1.0) > 0.2
    # Where the driver does not drift, the steering is the PID's on the whole error, as it
    # was (the paper's presets have no drift), to the bit.
    rng = np.random.default_rng(1)
    for _ in range(200):
        ct, bend, integral, previous = rng.normal(0.0, [0.5, 0.01, 0.5, 0.5])
        preview, moving = rng.uniform(4.0, 20.0), rng.uniform(0.0, 30.0)
        has_previous, integrate = rng.random(2) < 0.5
        common = (dt, g.kp, g.ki, g.kd, g.integral_limit)
        got = CPU.steering(ct, 0.0, bend, preview, integral, previous, has_previous,
                           integrate, *common, 5.0, 0.6, 0.002, moving)  # fmt: skip
        error = ct - 0.5 * preview * preview * bend
        out, kept = CPU.pid(error, integral, previous, has_previous, dt, g.kp, g.ki, g.kd,
                            g.integral_limit, integrate)  # fmt: skip
        commanded = bend + out * 2.0 / (preview * preview)
        angle = scalar_math.arctan(5.0 * commanded) + 0.002 * moving * moving * bend
        assert got == (min(max(angle / 0.6, -1.0), 1.0), kept, error)


def test_the_inverted_longitudinal_model_agrees_for_every_vehicle_type(situations):
    """The CPU's model of each type beside MJX's packed table of all three (its torque
    curves padded to one length)."""
    s = situations
    models = [LongitudinalModel.from_params(load_vehicle(kind)) for kind in VEHICLE_TYPES]
    packed = jax.tree.map(jnp.asarray, traffic.pack_longitudinal(models))
    kind = np.arange(N) % len(models)
    lon = jax.tree.map(lambda a: a[kind], packed)
    speed = np.abs(s["speed"]) * 1.3
    cpu_pedals = np.array([models[k].pedals(s["accel"][i], speed[i]) for i, k in enumerate(kind)])
    cpu_accel = np.array([models[k].max_accel(speed[i]) for i, k in enumerate(kind)])
    throttle, brake = traffic.pedals_for(lon, jnp.asarray(s["accel"]), jnp.asarray(speed))
    np.testing.assert_allclose(np.stack([throttle, brake], 1), cpu_pedals, **TOLERANCE)
    np.testing.assert_allclose(
        np.asarray(traffic.max_accel(lon, jnp.asarray(speed))), cpu_accel, **TOLERANCE
    )
    # Both pedals are used, and part throttle in more than one gear.
    assert (cpu_pedals[:, 1] > 0).any() and (
        (cpu_pedals[:, 0] > 0) & (cpu_pedals[:, 0] < 1)
    ).sum() > N // 4


def test_the_steering_and_speed_controllers_agree_over_a_drive():
    """The CPU's controller (its PIDs holding their state) and the kernels stepped with
    MJX's state arrays, over the same 100 ticks of errors, curvatures and a lane change."""
    params = load_vehicle("car")
    cpu = VehicleController(default_control(), params)
    cfg = cpu.cfg
    g, gs = cfg.steer, cfg.speed
    integral = previous = speed_integral = speed_previous = reference = jnp.zeros(())
    has_previous = has_reference = jnp.zeros((), bool)
    rng = np.random.default_rng(3)
    lon = jax.tree.map(jnp.asarray, traffic.pack_longitudinal([cpu.longitudinal]))
    steering, reference_of, pid = (
        jax.jit(f) for f in (traffic.K.steering, traffic.K.speed_reference, traffic.K.pid)
    )
    pedals_of = jax.jit(traffic.pedals_for)
    for tick in range(100):
        error, curvature = rng.normal(0.0, 0.4), rng.normal(0.0, 0.002)
        speed, planned = 15.0 + rng.normal(0.0, 3.0), rng.normal(0.0, 1.0)
        changing = 30 <= tick < 60
        drift = 0.0 if changing else rng.normal(0.0, 0.3)
        steer = cpu.steering(error, curvature, speed, 0.05, transient=changing, drift=drift)
        pedals = cpu.pedals(planned, speed, False, 0.05)
        jax_steer, integral, previous = steering(
            error, drift, curvature, cpu.preview_distance(speed), integral, previous, has_previous,
            not changing, 0.05, g.kp, g.ki, g.kd, g.integral_limit, cpu.wheelbase, cpu.max_steer,
            cpu.understeer, speed,
        )  # fmt: skip
        reference = reference_of(
            reference, has_reference, planned, speed, 0.05, cfg.reference_window
        )
        trim, speed_integral = pid(
            reference - speed, speed_integral, speed_previous, has_reference, 0.05,
            gs.kp, gs.ki, gs.kd, gs.integral_limit, True,
        )  # fmt: skip
        speed_previous, has_previous, has_reference = reference - speed, True, True
        throttle, brake = pedals_of(lon, (planned + trim)[None], jnp.asarray([speed]))
        np.testing.assert_allclose(float(jax_steer), steer, **TOLERANCE)
        np.testing.assert_allclose([float(throttle[0]), float(brake[0])], pedals, **TOLERANCE)
    assert cpu.steer_pid.integral != 0.0 and cpu.speed_pid.integral != 0.0


def _driver(s: dict, i: int):
    from maya_mj.traffic.drivers import DriverProfile

    fields = DriverProfile.__dataclass_fields__
    profile = {k: float(s[k][i]) for k in fields if k in s}
    return DriverProfile(**profile | {"improved_idm": bool(profile["improved_idm"])})


def test_the_realistic_drivers_drift_and_vary_alike(situations):
    """The lane keeper's drift (held inside the markings) and a manoeuvre's varied length."""
    s = situations
    rng = np.random.default_rng(11)
    columns = [
        rng.normal(0.0, 0.6, N), rng.normal(0.0, 0.2, N), rng.uniform(0.0, 0.75, N),
        rng.normal(0.0, 1.0, N), np.full(N, 0.05), np.full(N, 10.0), s["width"],
        rng.uniform(1.7, 2.6, N), np.full(N, 0.1),
    ]  # fmt: skip
    cpu = _cpu(CPU.wander, *columns)
    np.testing.assert_allclose(
        np.asarray(traffic.K.wander(*map(jnp.asarray, columns))), cpu, **TOLERANCE
    )
    room = np.maximum(0.5 * (columns[6] - columns[7]) - 0.1, 0.0)
    assert (np.abs(cpu) <= room + 1e-12).all() and (np.abs(cpu) == room).any()
    columns = [s["lane_change_duration"], rng.uniform(-1.0, 1.0, N), np.full(N, 0.25)]
    cpu = _cpu(CPU.lane_change_nominal, *columns)
    np.testing.assert_allclose(
        np.asarray(traffic.K.lane_change_nominal(*map(jnp.asarray, columns))), cpu, **TOLERANCE
    )
    assert np.all(np.abs(cpu / columns[0] - 1.0) <= 0.25 + 1e-12)


_CACHE_PROBE = """
import json
from maya_mj.traffic.kernels import CPU
CPU.idm(25.0, 30.0, 40.0, 20.0, 1.5, 2.5, 1.5, 2.0, 0.0)  # calls idm_interaction
CPU.steering(
    0.1, 0.0, 0.0, 10.0, 0.0, 0.0, False, True, 0.05, 1.0, 0.1, 0.0, 1.0, 2.7, 0.6, 0.002, 20.0
)
stats = {name: getattr(CPU, name).stats for name in ("idm", "steering")}
print(json.dumps({k: [len(v.cache_hits), len(v.cache_misses)] for k, v in stats.items()}))
"""


def test_a_new_process_reuses_the_compiled_kernels(tmp_path):
    """A kernel that calls another is found in numba's cache by the next process (it was
    compiled anew in every process, and its cache index grew by an entry each time)."""
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [
        json.loads(
            subprocess.run(
                [sys.executable, "-c", _CACHE_PROBE],
                env=env,
                capture_output=True,
                text=True,
                check=True,
                timeout=300,
            ).stdout  # fmt: skip
        )
        for _ in range(2)
    ]
    assert runs[0] == {"idm": [0, 1], "steering": [0, 1]}  # compiled, into the new folder
    assert runs[1] == {"idm": [1, 0], "steering": [1, 0]}  # found there
