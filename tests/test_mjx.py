"""The MJX backend on CPU JAX: its physics is the CPU backend's, its traffic behaves."""

from __future__ import annotations

import re

import numpy as np
import pytest

jax = pytest.importorskip("jax")
pytest.importorskip("mujoco.mjx")

import jax.numpy as jnp  # noqa: E402

from maya_mj.backends.mjx import configure_jax, physics  # noqa: E402
from maya_mj.backends.mjx.world import World, WorldConfig, rollout  # noqa: E402
from maya_mj.traffic.intents import Intent  # noqa: E402
from maya_mj.vehicle.dynamics import Controls  # noqa: E402
from maya_mj.vehicle.fleet import Fleet  # noqa: E402
from maya_mj.vehicle.params import load_vehicle  # noqa: E402
from maya_mj.world.highway import HighwayConfig, build_highway  # noqa: E402
from maya_mj.world.scene import build_scene  # noqa: E402

configure_jax()  # the kernels below run without a World, which would set it


def _controls(t: float):
    """A drive: throttle, a weave of the wheel, then light braking (each vehicle its own)."""
    throttle = np.array([0.5, 0.4, 0.7]) if t < 3.0 else np.zeros(3)
    brake = np.zeros(3) if t < 3.0 else np.array([0.15, 0.1, 0.1])
    steering = np.full(3, 0.08 * np.sin(2 * np.pi * t / 4.0)) * (t > 1.0)
    return throttle, brake, steering


def test_the_mjx_physics_follows_the_cpu_backend_within_5_cm_and_half_a_kmh_over_5_s():
    hd_map = build_highway(HighwayConfig())
    params = [load_vehicle(kind) for kind in ("car", "suv", "truck")]
    named = [(f"v{i}", p) for i, p in enumerate(params)]
    scene = build_scene(hd_map, named, 0.005)
    fleet = Fleet(scene.model, named)
    start = np.array([[100.0 + 150.0 * i, -17.75 + 40.0 * i] for i in range(3)])
    for i, (x, y) in enumerate(start):
        fleet.place(i, x, y, 0.0, speed=15.0)
    body = physics.body_model(params, 0.005, int(scene.model.opt.integrator))
    data = physics.place(
        physics.initial_bodies(body, 3),
        jnp.asarray(start[:, 0]),
        jnp.asarray(start[:, 1]),
        jnp.zeros(3),
        jnp.asarray([p.chassis.com_height for p in params]),
        jnp.full(3, 15.0),
    )
    state = jax.tree.map(jnp.asarray, fleet.state)
    arrays = jax.tree.map(jnp.asarray, fleet.arrays)
    substep = jax.jit(physics.make_substep(body, fleet.road, fleet.packed_conditions))
    for k in range(1000):  # 5 s
        throttle, brake, steering = _controls(k * 0.005)
        fleet.throttle[:], fleet.brake[:], fleet.steering[:] = throttle, brake, steering
        fleet.step(1)
        controls = Controls(*(jnp.asarray(c) for c in (throttle, brake, np.zeros(3), steering)))
        data, state, _ = substep(data, state, controls, arrays, body.model)
    qadr = [fleet.model.jnt_qposadr[fleet.model.body_jntadr[b]] for b in fleet.body_id]
    cpu_position = np.array([fleet.data.qpos[a : a + 3] for a in qadr])
    cpu_velocity = np.array([fleet.data.qvel[a : a + 3] for a in fleet.dof_adr])
    assert np.linalg.norm(cpu_velocity, axis=1).min() > 10.0  # they did drive
    position_error = np.linalg.norm(cpu_position - np.asarray(data.qpos[:, :3]), axis=1)
    speed_error = np.abs(
        np.linalg.norm(cpu_velocity, axis=1) - np.linalg.norm(np.asarray(data.qvel[:, :3]), axis=1)
    )
    assert position_error.max() < 0.05, position_error
    assert 3.6 * speed_error.max() < 0.5, speed_error


def _chassis_step(mass_matrix: str | None):
    params = [load_vehicle(kind) for kind in ("car", "suv", "truck")]
    body = physics.body_model(params, 0.005, 0, mass_matrix)
    return body, jax.jit(jax.vmap(physics.mjx.step, in_axes=(body.in_axes, 0)))


@pytest.mark.parametrize(
    "mass_matrix, calls", [(None, set()), ("dense", {"lapack_dpotrf_ffi", "lapack_dtrsm_ffi"})]
)
def test_on_cpu_jax_the_chassis_mass_matrix_is_factored_without_lapack(mass_matrix, calls):
    """A dense mass matrix goes through jaxlib's batched LAPACK on CPU, which hung at 3,000
    vehicles on two cores; CPU JAX's default layout is plain JAX that XLA fuses."""
    body, step = _chassis_step(mass_matrix)
    module = step.lower(body.model, physics.initial_bodies(body, 3)).as_text()
    assert set(re.findall(r"custom_call @(\w+)", module)) == calls


def test_the_dense_and_sparse_mass_matrices_move_the_chassis_alike():
    pushed = []
    for layout in ("dense", "sparse"):
        body, step = _chassis_step(layout)
        zero = jnp.zeros(3)
        data = physics.place(
            physics.initial_bodies(body, 3), zero, zero, zero, jnp.full(3, 0.5), jnp.full(3, 10.0)
        )
        wrench = jnp.array([[900.0, 150.0, -20.0, 40.0, -60.0, 300.0]] * 3)
        data = data.replace(xfrc_applied=data.xfrc_applied.at[:, 1].set(wrench))
        for _ in range(200):  # 1 s
            data = step(body.model, data)
        pushed.append(np.asarray(data.qpos))
    assert np.abs(pushed[0][:, 0]).min() > 5.0  # they moved
    np.testing.assert_allclose(pushed[0], pushed[1], rtol=0, atol=1e-9)


def test_an_unknown_mass_matrix_layout_is_refused_by_name():
    with pytest.raises(ValueError, match="mass_matrix='banded'"):
        _chassis_step("banded")


@pytest.fixture(scope="module")
def frames():
    """Three worlds of 12 vehicles for 30 s: seeds 3, 4 and 3 again."""
    world = World(build_highway(HighwayConfig()), WorldConfig(vehicles=12))
    chunks = list(rollout(world, np.array([3, 4, 3]), 30.0, chunk_readouts=50))
    assert [c[0] for c in chunks] == [0, 50, 100]
    return {k: np.concatenate([c[1][k] for c in chunks]) for k in chunks[0][1]}, world


def test_a_world_is_its_seed(frames):
    f, _ = frames
    for key, values in f.items():
        assert np.array_equal(values[:, 0], values[:, 2]), key
    assert not np.array_equal(f["x"][:, 0], f["x"][:, 1])


def test_traffic_drives_its_lanes_and_changes_them_with_the_signal_on(frames):
    f, world = frames
    on = f["active"]
    assert on.mean() > 0.9
    speed = f["speed"][on]
    assert 15.0 < np.median(speed) < 40.0 and speed.min() > -0.5
    intents = f["intent"][on]
    changing = np.isin(intents, [int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT)])
    assert changing.any() and (intents == int(Intent.LANE_KEEP)).mean() > 0.4
    signal = f["signal_left"][on] | f["signal_right"][on]
    assert np.array_equal(signal, changing)
    left = intents == int(Intent.CHANGE_LANE_LEFT)
    assert np.array_equal(f["signal_left"][on], left)
    # Outside lane changes, vehicles keep within their lane: d is the lane's offset +-.
    offset = f["d"] - world.lanes_np.road_offset[0]  # lanes 6.5 m apart from the outer one
    within = np.abs(((offset + 3.25) % 6.5) - 3.25)
    assert np.percentile(within[on][~changing], 99) < 1.0


REALISTIC_ROAD = HighwayConfig(lane_width=3.6)  # the realistic variant's lanes


def _realistic(jitter: float) -> WorldConfig:
    """The CPU planner's realistic drivers: a spread of 0.25-0.75 m about a line of their
    own, and lane changes whose length varies by ``jitter`` from one to the next."""
    import dataclasses

    from maya_mj.traffic.drivers import DriverConfig

    cfg = WorldConfig(vehicles=12)
    return dataclasses.replace(
        cfg,
        drivers=DriverConfig(lateral_wander=(0.25, 0.75), lane_position=0.2),
        planner=dataclasses.replace(cfg.planner, lane_change_jitter=jitter, wander_time=5.0),
    )


@pytest.fixture(scope="module")
def realistic():
    world = World(build_highway(REALISTIC_ROAD), _realistic(0.25))
    chunks = list(rollout(world, np.array([3, 4]), 20.0, chunk_readouts=50))
    return world, {k: np.concatenate([c[1][k] for c in chunks]) for k in chunks[0][1]}


def test_the_realistic_drivers_wander_about_their_own_lines(frames, realistic):
    """Lane keepers drift about their own lines without touching the markings, and a lane
    change that ends leaves its car at the new lane's centre, the drift afresh from there."""
    plain, _ = frames
    world, f = realistic
    changes = (int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT))

    def keeping_offsets(frames):
        on = frames["active"][25:] & ~np.isin(frames["intent"][25:], changes)  # after 5 s
        return frames["lane_offset"][25:][on]

    drift, centred = keeping_offsets(f), keeping_offsets(plain)
    assert np.std(centred) < 0.1 < 0.2 < np.std(drift)
    # A car's side stays off the markings, but for the steering's lag on a few frames; no
    # lane keeper's centre crosses one.
    assert np.percentile(np.abs(drift), 99) < 0.5 * (3.6 - 1.75) and np.abs(drift).max() < 1.8
    state = world.init(3)
    n = state.vehicles.active.shape[0]
    change = state.change._replace(
        active=jnp.ones(n, bool),
        elapsed=state.change.duration - 1e-3,  # every change ends on this tick
        start_speed=jnp.full(n, 20.0),
    )
    state = state._replace(change=change, vehicles=state.vehicles._replace(wander=jnp.full(n, 0.7)))
    after = jax.jit(world.tick)(state).vehicles.wander
    assert np.abs(np.asarray(after)).max() < 0.35  # one tick's step from 0, not from 0.7


@pytest.mark.slow
def test_the_realistic_drivers_vary_the_length_of_their_lane_changes(realistic):
    """The same worlds without the jitter begin their first lane change on the same tick
    and end it at another."""
    _, f = realistic
    steady = World(build_highway(REALISTIC_ROAD), _realistic(0.0))
    chunks = list(rollout(steady, np.array([3, 4]), 20.0, chunk_readouts=50))
    g = {k: np.concatenate([c[1][k] for c in chunks]) for k in chunks[0][1]}

    def first_change(frames):
        signal = frames["signal_left"] | frames["signal_right"]
        readout, world_, slot = np.nonzero(signal)
        first = np.argmin(readout)
        w, k, start = world_[first], slot[first], readout[first]
        length = np.argmin(signal[start:, w, k])  # readouts until the signal goes off
        return (start, w, k), length

    (where, jittered), (same, plain_length) = first_change(f), first_change(g)
    assert where == same and jittered != plain_length


def test_vehicles_leave_at_the_road_end_and_new_ones_enter(frames):
    f, _ = frames
    for w in range(2):
        uids = np.unique(f["uid"][:, w][f["active"][:, w]])
        assert uids.max() >= 12  # new uids after the first twelve
        # A uid is one vehicle: it lives in one slot, on consecutive readouts.
        for uid in uids:
            readout, slot = np.nonzero((f["uid"][:, w] == uid) & f["active"][:, w])
            assert len(set(slot)) == 1
            assert np.all(np.diff(readout) == 1)


def test_a_curved_road_is_refused_with_the_lane_named():
    with pytest.raises(ValueError, match="bends by .* straight lanes only"):
        World(build_highway(HighwayConfig(curve_amplitude=20.0)))


def test_generate_on_mjx_writes_the_schema_and_verifies(tmp_path):
    from test_generate import config

    from maya_mj.generate import generate
    from maya_mj.record.dataset import read_split, verify
    from maya_mj.record.schema import INTENT_NAMES

    cfg = config(tmp_path, "A", backend="mjx")  # no ramp traffic: the backend's default
    assert not cfg.ramp_traffic
    manifest = generate(cfg, progress=False)
    assert manifest["splits"]["train"]["sequences"] == 516
    assert verify(cfg.out).ok
    # Where the time went: every episode of every shard was one world of some round.
    spent = manifest["generation"]
    episodes = sum(last - first + 1 for first, last in (s["seeds"] for s in manifest["shards"]))
    assert spent["rounds"] >= 1 and spent["worlds"] >= episodes
    assert spent["rollout_seconds"] > 0 and spent["recording_seconds"] > 0
    train = read_split(cfg.out, "train")
    assert train.frames["s"].shape == (516, 12)
    assert set(train.context["vehicle_type"].tolist()) <= {"car", "suv", "truck"}
    seeds = set(train.context["seed"].tolist())
    assert len(seeds) >= 2 and not seeds & set(read_split(cfg.out, "test").context["seed"].tolist())
    intents = train.frames["intent"]
    assert INTENT_NAMES.index("car_follow") not in intents
    assert np.isin(intents, [1, 2]).any(axis=1).mean() > 0.15
    step = np.diff(train.frames["s"], axis=1)
    assert np.median(np.abs(step - 0.2 * train.frames["speed"][:, 1:])) < 0.3
    # The MJX backend refuses what it does not model, naming the option.
    with pytest.raises(ValueError, match="ramp_traffic=false"):
        config(tmp_path, "A", backend="mjx", ramp_traffic=True)
    with pytest.raises(ValueError, match="backend=mjx models the plain highway"):
        config(tmp_path, "C", backend="mjx", ramp_traffic=False)


def test_the_recording_workers_import_no_jax():
    """The MJX backend records in spawned processes while the device steps; one that
    imported JAX would start in seconds instead of one."""
    import subprocess
    import sys

    probe = "import sys, maya_mj.generation.batched; print('jax' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"


@pytest.mark.parametrize(
    ("part", "option", "value"),
    [
        ("planner", "exit_share", 0.3),
        ("planner", "lane_change_notice", "body"),
        ("planner", "lane_change_abort_share", 0.04),
    ],
)
def test_an_option_the_backend_does_not_model_is_refused_by_name(part, option, value):
    import dataclasses

    from maya_mj.backends.mjx.world import check_supported

    cfg = WorldConfig()
    check_supported(cfg)  # the defaults are what the backend models
    changed = dataclasses.replace(
        cfg, **{part: dataclasses.replace(getattr(cfg, part), **{option: value})}
    )
    with pytest.raises(ValueError, match=rf"^{part}\.{option}=.*does not model it"):
        World(build_highway(HighwayConfig()), changed)
