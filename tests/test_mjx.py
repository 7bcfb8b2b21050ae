"""The MJX backend on CPU JAX: its physics is the CPU backend's, its traffic behaves."""

from __future__ import annotations

import re

import numpy as np
import pytest

jax = pytest.importorskip("jax")
pytest.importorskip("mujoco.mjx")

import jax.numpy as jnp  # noqa: E402
from mjx_plans import plan_tick  # noqa: E402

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
    substep = jax.jit(
        physics.make_substep(body, fleet.road, fleet.packed_conditions, fleet.tyre_curves)
    )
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
    "mass_matrix, calls", [("sparse", set()), ("dense", {"lapack_dpotrf_ffi", "lapack_dtrsm_ffi"})]
)
def test_on_cpu_jax_the_chassis_mass_matrix_is_factored_without_lapack(mass_matrix, calls):
    """A dense mass matrix goes through jaxlib's batched LAPACK on CPU, which hung at 3,000
    vehicles on two cores; CPU JAX's default layout is plain JAX that XLA fuses."""
    body, step = _chassis_step(mass_matrix)
    module = step.lower(body.model, physics.initial_bodies(body, 3)).as_text()
    assert set(re.findall(r"custom_call @(\w+)", module)) == calls


def test_the_default_chassis_step_is_the_closed_form_with_no_library_calls():
    params = [load_vehicle(kind) for kind in ("car", "suv", "truck")]
    body = physics.body_model(params, 0.005, 0)
    assert body.mass_matrix == "diagonal"
    step = jax.jit(lambda c, w: physics.free_body_step(c, w, body.model, 0.005, body.gravity))
    module = step.lower(physics.initial_bodies(body, 3), jnp.zeros((3, 6))).as_text()
    assert "custom_call" not in module and "while" not in module, "nothing factored or looped"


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


def test_the_closed_form_free_body_moves_the_chassis_as_mjx_step_does():
    """The diagonal layout's step against mjx.step, for three vehicle types pushed by a
    wrench and tumbling (the gyroscopic term ω × Iω at work), over 1 s."""
    mjx_body, mjx_step = _chassis_step("sparse")
    params = [load_vehicle(kind) for kind in ("car", "suv", "truck")]
    free = physics.body_model(params, 0.005, 0, "diagonal")
    zero = jnp.zeros(3)
    start = (zero, zero, jnp.asarray([0.3, -0.2, 0.1]), jnp.full(3, 0.5), jnp.full(3, 10.0))
    wrench = jnp.array(
        [[900.0, 150.0, -20.0, 40.0, -60.0, 300.0], [-300.0, 800.0, 9000.0, 500.0, 20.0, -90.0],
         [2000.0, -100.0, 1e5, -800.0, 900.0, 40.0]]
    )  # fmt: skip
    spin = jnp.array([[0.4, -0.3, 0.8], [1.5, 0.2, -0.6], [0.0, 0.9, 0.1]])

    def spun(data):
        return data.replace(qvel=data.qvel.at[:, 3:].set(spin))

    reference = spun(physics.place(physics.initial_bodies(mjx_body, 3), *start))
    reference = reference.replace(xfrc_applied=reference.xfrc_applied.at[:, 1].set(wrench))
    chassis = spun(physics.place(physics.initial_bodies(free, 3), *start))
    assert isinstance(chassis, physics.Chassis)
    step = jax.jit(physics.free_body_step, static_argnums=(3, 4))
    for _ in range(200):
        reference = mjx_step(mjx_body.model, reference)
        chassis = step(chassis, wrench, free.model, 0.005, free.gravity)
    assert np.abs(np.asarray(chassis.qpos[:, :2])).max(axis=1).min() > 5.0, "they moved"
    for field in ("qpos", "qvel", "qacc"):
        np.testing.assert_allclose(
            getattr(chassis, field), getattr(reference, field), rtol=0, atol=1e-9, err_msg=field
        )


def test_footprints_overlap_where_their_rectangles_intersect():
    """The separating-axis test written out per pair gives shapely's intersections of the
    vehicles' rectangles: random poses of cars to trucks on a stretch of road where about
    half of them touch another, an inactive vehicle overlapping none, and pairs a
    centimetre apart or into each other at every relative heading."""
    from shapely.geometry import Polygon

    def rectangle(x, y, yaw, length, width):
        c, s = np.cos(yaw), np.sin(yaw)
        corners = [(0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5)]
        return Polygon(
            [(x + c * u * length - s * v * width, y + s * u * length + c * v * width)
             for u, v in corners]
        )  # fmt: skip

    def expected(x, y, yaw, length, width, active):
        shapes = [rectangle(*pose) for pose in zip(x, y, yaw, length, width, strict=True)]
        n = len(shapes)
        return [
            bool(active[i])
            and any(active[j] and shapes[i].intersects(shapes[j]) for j in range(n) if j != i)
            for i in range(n)
        ]

    rng = np.random.default_rng(0)
    overlaps = jax.jit(physics.footprint_overlaps)
    touching = 0
    for _ in range(40):
        n = 12
        x, y = rng.uniform(0, 60, n), rng.uniform(0, 12, n)
        yaw = rng.uniform(-np.pi, np.pi, n)
        length, width = rng.uniform(3.5, 12, n), rng.uniform(1.6, 2.6, n)
        active = rng.random(n) < 0.9
        want = expected(x, y, yaw, length, width, active)
        np.testing.assert_array_equal(overlaps(x, y, yaw, length, width, active), want)
        touching += sum(want)
    assert 0.2 < touching / (40 * 12) < 0.8, touching  # both answers well tried
    # A car beside a truck turned by each heading, moved along the line between them until
    # its corner is 1 cm short of the truck's footprint, then 1 cm into it.
    size = np.array([4.5, 12.0]), np.array([1.8, 2.5])
    for turn in np.linspace(0.0, np.pi, 13):
        yaw = np.array([turn, 0.3])
        truck = rectangle(0.0, 0.0, 0.3, 12.0, 2.5)
        direction = np.array([np.cos(1.1), np.sin(1.1)])
        for gap, touch in ((0.01, False), (-0.01, True)):
            lo, hi = 0.0, 20.0  # bisect the distance at which the two just touch
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                car = rectangle(*(mid * direction), turn, 4.5, 1.8)
                lo, hi = (mid, hi) if car.intersects(truck) else (lo, mid)
            at = (hi + gap) * direction
            x, y = np.array([at[0], 0.0]), np.array([at[1], 0.0])
            got = overlaps(x, y, yaw, *size, np.ones(2, bool))
            assert list(np.asarray(got)) == [touch, touch], (turn, gap)


def test_the_diagonal_layout_refuses_an_integrator_it_does_not_integrate_as():
    params = [load_vehicle("car")]
    with pytest.raises(ValueError, match="integrator=1: the diagonal layout"):
        physics.body_model(params, 0.005, 1, "diagonal")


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


def test_a_world_carries_its_state_alone_and_reads_out_in_the_recorded_precision(frames):
    """The vehicle types' parameters are gathered by kind where they are used, not copied
    into each world's state (they were 80 % of its bytes, moved through every step); the
    frames come back in float32, as the dataset keeps them, and int32."""
    f, world = frames
    state = world.init(0, world.map, 12)
    per_vehicle = sum(leaf.nbytes for leaf in jax.tree.leaves(state)) / 12
    assert per_vehicle < 1000, per_vehicle
    assert f["x"].dtype == np.float32 and f["uid"].dtype == np.int32
    assert f["active"].dtype == bool


def test_each_world_starts_at_its_own_spacing_as_fast_as_its_queues_flow():
    """A congested world's first vehicles start closer than a free-flowing one's (each
    world its own spacing, none closer than the World's places allow), and, as on the CPU
    backend, none faster than its gap to the one ahead on its lane lets it flow, nor than
    it could brake to that one's speed in the gap."""
    cfg = WorldConfig(vehicles=60, spawn_spacing=15.0, spawn_speed="flow")
    world = World(build_highway(HighwayConfig()), cfg)
    states = world.init_many([0, 1], capacity=[60, 20], spacing=[15.0, 35.0])
    lanes, length = world.map_np.lanes, np.asarray(world.length)
    capped = 0
    for w, spacing in enumerate((15.0, 35.0)):
        v = jax.tree.map(lambda a, w=w: np.asarray(a)[w], states.vehicles)
        d = jax.tree.map(lambda a, w=w: np.asarray(a)[w], states.drivers)
        kind = np.asarray(states.kind)[w]
        on = np.flatnonzero(v.active)
        assert len(on) == (60, 20)[w]
        steps = (v.s[on] - lanes.start[v.lane[on]] - 15.0) / spacing
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
        for lane in np.unique(v.lane[on]):
            queue = sorted(on[v.lane[on] == lane], key=lambda k: -v.s[k])
            for i, k in enumerate(queue):
                expected = lanes.speed_limit[lane] * d.speed_factor[k] * 0.85
                if i:
                    ahead = queue[i - 1]
                    gap = v.s[ahead] - v.s[k] - 0.5 * (length[kind[ahead]] + length[kind[k]])
                    room = max(gap - d.min_gap[k], 0.0)
                    bound = min(
                        room / d.time_headway[k],
                        v.speed[ahead] + np.sqrt(2.0 * d.comfort_decel[k] * room),
                    )
                    capped += bound < expected
                    expected = min(expected, bound)
                # The speed as the body moves (sensed from its velocity after the spawn).
                assert v.speed[k] == pytest.approx(expected, abs=1e-6)
    assert capped > 5, "the tight world's queues hold some of its vehicles back"
    with pytest.raises(ValueError, match="spacing=10.0 m: no world's vehicles start closer"):
        world.init_many([0], capacity=[10], spacing=[10.0])


def test_a_vehicle_entering_behind_a_slow_one_starts_as_its_gap_lets_it_flow_on_mjx():
    """The CPU backend's rule (tests/test_realism.py, which also holds the paper's presets'
    to the traffic's speed): a slot refilled at a carriageway's start 11 m behind a car at
    10 m/s starts as its 6.4 m gap lets it flow."""
    from maya_mj.backends.mjx import traffic
    from maya_mj.world.road_tables import MAIN_ENTRY

    cfg = WorldConfig(vehicles=7, spawn_spacing=10.0, spawn_speed="flow", ramp_share=0.0,
                      mix={"car": 1.0})  # fmt: skip
    world = World(build_highway(HighwayConfig()), cfg)
    m, lanes = world.map, world.map_np.lanes
    entries = np.flatnonzero(lanes.entry == MAIN_ENTRY)
    assert len(entries) == 6
    state = jax.tree.map(lambda a: a[0], world.init_many([0], capacity=[7]))
    lane = jnp.asarray(np.concatenate([[entries[0]], entries]))
    s = jnp.asarray(lanes.start[np.asarray(lane)] + 16.0)
    slow = jnp.arange(7) > 0  # every entry has a slow car ahead, slot 0 is free
    body, drive, (x, y, yaw) = world._place(m, state, slow, lane, s, jnp.full(7, 10.0))
    v = state.vehicles._replace(lane=lane, s=s, x=x, y=y, yaw=yaw, speed=jnp.full(7, 10.0),
                                active=slow)  # fmt: skip
    state = jax.jit(world._respawn)(m, state._replace(body=body, drive=drive, vehicles=v))
    v, d = state.vehicles, state.drivers
    assert bool(v.active[0])
    here = int(v.lane[0])
    assert float(v.s[0]) == pytest.approx(float(lanes.start[here]) + 5.0)
    cruise = min(float(lanes.speed_limit[here] * d.speed_factor[0] * 0.85), 10.0)
    gap = 16.0 - 5.0 - float(world.length[0])
    flowing = float(
        traffic.K.spawn_speed(
            cruise, gap, 10.0, d.min_gap[0], d.time_headway[0], d.comfort_decel[0]
        )
    )
    assert flowing < cruise
    assert float(v.speed[0]) == pytest.approx(flowing, abs=1e-9)
    with pytest.raises(ValueError, match="spawn_speed='fast' must be one of cruise"):
        World(build_highway(HighwayConfig()), WorldConfig(spawn_speed="fast"))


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
    offset = f["d"] - world.map_np.lanes.road_offset[0]  # lanes 6.5 m apart from the outer one
    within = np.abs(((offset + 3.25) % 6.5) - 3.25)
    assert np.percentile(within[on][~changing], 99) < 1.0


REALISTIC_ROAD = HighwayConfig(lane_width=3.6)  # the realistic variant's lanes


def _realistic(jitter: float) -> WorldConfig:
    """The CPU planner's realistic drivers: a spread of 0.25-0.75 m about a line of their
    own, and lane changes whose length varies by ``jitter`` from one to the next."""
    import dataclasses

    from maya_mj.traffic.drivers import DriverConfig

    # The carriageways' traffic alone, as the drift was calibrated on: no merges or exits.
    cfg = WorldConfig(vehicles=12, ramp_share=0.0)
    return dataclasses.replace(
        cfg,
        drivers=DriverConfig(lateral_wander=(0.25, 0.75), lane_position=0.2),
        planner=dataclasses.replace(
            cfg.planner, lane_change_jitter=jitter, wander_time=5.0, exit_share=0.0
        ),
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
    state = world.init(3, world.map, world.cfg.vehicles)
    n = state.vehicles.active.shape[0]
    change = state.change._replace(
        active=jnp.ones(n, bool),
        elapsed=state.change.duration - 1e-3,  # every change ends on this tick
        start_speed=jnp.full(n, 20.0),
    )
    state = state._replace(change=change, vehicles=state.vehicles._replace(wander=jnp.full(n, 0.7)))
    after = jax.jit(lambda st: world.tick(world.map, st))(state).vehicles.wander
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


BENDY = HighwayConfig(lane_width=3.6, road_width=30.0, curve_amplitude=40.0, curve_wavelength=700.0)


@pytest.fixture(scope="module")
def own_roads():
    """Two worlds of one World, each on a road of its own: a straight one with 3.75 m lanes
    holding 8 vehicles, and the realistic highway's tightest bend holding 12. Every
    driver gives up every lane change, and all are discretionary: no ramp traffic (a merge
    is never given up)."""
    import dataclasses

    cfg = WorldConfig(vehicles=12, ramp_share=0.0)
    cfg.planner = dataclasses.replace(cfg.planner, lane_change_abort_share=1.0, exit_share=0.0)
    template = build_highway(HighwayConfig(lane_width=3.5, road_width=30.0))
    # On the bend the ramps' way points close up (1.80 m at the least): the search is sized
    # for 1.7 m, as the realistic generator's.
    world = World(template, cfg, map_size=(501, 1200), shortest_segment=1.7)
    maps = world.world_maps(
        [build_highway(HighwayConfig(lane_width=3.75, road_width=30.0)), build_highway(BENDY)]
    )
    chunks = list(rollout(world, np.array([3, 4]), 40.0, 50, maps, np.array([8, 12])))
    return {k: np.concatenate([c[1][k] for c in chunks]) for k in chunks[0][1]}


@pytest.mark.slow
def test_each_world_drives_its_own_road_with_its_own_traffic(own_roads):
    f = own_roads
    active = f["active"].sum(axis=2)
    assert active[:, 0].max() == 8 and active[:, 1].max() == 12
    # The frames' float32, as the dataset keeps them.
    assert set(np.unique(f["lane_width"][:, 0][f["active"][:, 0]])) == {np.float32(3.75)}
    assert set(np.unique(f["lane_width"][:, 1][f["active"][:, 1]])) == {np.float32(3.6)}
    # No vehicle is ever read out at the depot, nor braking as it was parked there, as one
    # was on the tick of its spawn: the first frame of a vehicle that enters at the road's
    # start has its pedals at rest.
    assert np.abs(f["y"][f["active"]]).max() < 60.0
    first = f["active"][1:] & ~f["active"][:-1]
    assert first.sum() > 5 and (f["brake"][1:][first] == 0).all()
    # On the bend the vehicles follow the road: they sway with it and point along it.
    on = f["active"][:, 1]
    assert np.ptp(f["y"][:, 1][on]) > 60.0
    assert np.percentile(np.abs(f["heading"][:, 1][on]), 99) < 0.06
    # They hold their lanes but for the lane changes they give up, which all of them do:
    # those turn back before the marking (0.5 x 3.6 m from the centre), all but a few.
    offset = np.abs(f["lane_offset"][:, 1][on])
    assert np.median(offset) < 0.5 and np.percentile(offset, 99) < 1.8


@pytest.mark.slow
def test_a_lane_change_given_up_steers_back_to_the_lane_it_left(own_roads):
    """Drivers who give every change up signal and move toward the marking, but each ends
    in the lane it began in, lane keeping to the labels throughout."""
    f = own_roads
    on = f["active"]
    signals = f["signal_left"] | f["signal_right"]
    assert signals[on].sum() > 20
    assert np.abs(f["lane_offset"][on & signals]).max() > 0.4
    changing = [int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT)]
    assert not np.isin(f["intent"][on], changing).any()
    for w in range(2):
        for uid in np.unique(f["uid"][:, w][on[:, w]]):
            lanes = f["lane_index"][:, w][on[:, w] & (f["uid"][:, w] == uid)]
            assert lanes[0] == lanes[-1], uid


def test_a_map_of_another_shape_is_refused_by_index():
    world = World(build_highway(HighwayConfig()), WorldConfig(vehicles=4))
    with pytest.raises(ValueError, match="map 0 has 8 lanes of traffic"):
        world.world_maps([build_highway(HighwayConfig(num_lane_left=2, num_lane_right=2))])
    with pytest.raises(ValueError, match="map 0 has a carriageway or link shorter"):
        world.world_maps([build_highway(HighwayConfig(road_length=900.0))])


def test_generate_on_mjx_writes_the_schema_and_verifies(tmp_path):
    from test_generate import config

    from maya_mj.generate import generate
    from maya_mj.record.dataset import read_split, verify
    from maya_mj.record.schema import INTENT_NAMES

    cfg = config(tmp_path, "A", backend="mjx", density=3.0)  # with the ramps' traffic
    assert cfg.ramp_traffic and cfg.variant == "realistic"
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
    # The realistic variant: each episode its own road and tracker, varied lane changes.
    widths = train.context["lane_width"]
    assert len(np.unique(np.round(widths, 3))) >= 2 and widths.min() >= 3.5 <= widths.max() <= 3.75
    assert np.std(np.diff(train.frames["heading"], axis=1)) > 1e-3  # the tracker's jitter
    durations = manifest["splits"]["train"]["lane_change_durations"]
    assert durations["p90"] - durations["p10"] > 2.0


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
        ("planner", "lane_change_notice", "body"),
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


@pytest.mark.parametrize("cfg", [{"ramp_share": 1.5}, {"planner": {"exit_share": -0.1}}])
def test_a_share_out_of_range_is_refused_by_name(cfg):
    from maya_mj.traffic.planner import PlannerConfig

    planner = PlannerConfig(**cfg.pop("planner", {}))
    with pytest.raises(ValueError, match=r"(ramp_share=1.5|planner.exit_share=-0.1) must be in"):
        World(build_highway(HighwayConfig()), WorldConfig(planner=planner, **cfg))


@pytest.mark.slow
def test_the_backends_make_alike_realistic_data(tmp_path):
    """Realistic dataset A with the ramps' traffic, from each backend (same seeds, each
    world its episode's road, density and tracker): the same intent frequencies, lane
    change durations and speeds, within what 22 episodes' sampling allows.

    Its speeds are a mixture, free flow near 28 m/s and a third of the episodes congested
    at 7-18 m/s, whose low quantiles lie in the gap between the two: there a point of the
    congested share moves them by a metre a second (p10 13.5 m/s on CPU, 14.5 on MJX,
    with 12.7 and 11.4 % of the frames under 16 m/s). So the shares under fixed speeds are
    compared there, as the intents' shares are, and the quantiles within the free flow."""
    from test_generate import config

    from maya_mj.generate import generate
    from maya_mj.record.dataset import read_split

    made = {}
    for backend in ("cpu", "mjx"):
        cfg = config(tmp_path / backend, "A", backend=backend, scale=0.01)
        manifest = generate(cfg, progress=False)
        recorded: dict[str, int] = {}
        for split in manifest["splits"].values():
            for intent, count in split["frames_by_intent_recorded"].items():
                recorded[intent] = recorded.get(intent, 0) + count
        total = sum(recorded.values())
        speeds = read_split(cfg.out, "train").frames["speed"].ravel()
        made[backend] = (
            {k: v / total for k, v in recorded.items()},
            manifest["splits"]["train"]["lane_change_durations"],
            speeds,
        )
    (cpu_shares, cpu_changes, cpu_speed), (mjx_shares, mjx_changes, mjx_speed) = made.values()
    for intent in set(cpu_shares) | set(mjx_shares):
        assert mjx_shares.get(intent, 0) == pytest.approx(cpu_shares.get(intent, 0), abs=0.03)
    for key in ("p10", "median", "p90"):
        assert mjx_changes[key] == pytest.approx(cpu_changes[key], abs=1.0), key
    for limit in (10.0, 16.0, 25.0):  # m/s: congested, its edge, the free flow's tail
        shares = np.mean(mjx_speed < limit), np.mean(cpu_speed < limit)
        assert shares[0] == pytest.approx(shares[1], abs=0.03), limit
    quantiles = [np.percentile(speeds, [50, 90]) for speeds in (mjx_speed, cpu_speed)]
    np.testing.assert_allclose(*quantiles, rtol=0.05)


@pytest.mark.parametrize(("gap", "changes"), [(8.0, False), (70.0, True)])
def test_behind_a_standing_vehicle_close_ahead_a_car_queues_instead_of_changing(gap, changes):
    """The CPU planner's rule: with a stopped leader nearer than it could steer out in, a
    car does not start a lane change (it would end up across both lanes); further back,
    with the left lane free, it does."""
    from maya_mj.backends.mjx import traffic

    world = World(build_highway(HighwayConfig()), WorldConfig(vehicles=2))
    state = world.init(0, world.map, 2)
    table = world.vehicle_table(state.kind)
    length = np.asarray(table.length)
    v = state.vehicles._replace(
        active=jnp.ones(2, bool),
        uid=jnp.array([0, 1]),
        lane=jnp.array([0, 0]),  # east_0, whose left neighbour east_1 is empty
        s=jnp.array([100.0, 100.0 + gap + 0.5 * length.sum()]),
        d=jnp.zeros(2),
        speed=jnp.array([15.0, 0.0]),
        target_speed=jnp.array([30.0, 30.0]),
        last_change=jnp.full(2, -100.0),
    )
    tick = world.cfg.planner.decision_ticks * 10  # a decision tick for uid 0
    plan = traffic.plan(
        world.cfg.planner, world.map.lanes, state.drivers, table.lon, table.length,
        v, state.change, 50.0, tick, world.control_dt, jax.random.PRNGKey(0),
    )  # fmt: skip
    assert bool(plan.change.active[0]) is changes


@pytest.fixture(scope="module")
def ramps():
    """Two worlds of 36 vehicles for 90 s, half the new vehicles entering by the ramp and all
    of those on the exit's carriageway bound for the exit. A change into the deceleration
    lane needs room for the longest change ahead in it, which at 30 m/s and the default 6 s
    it has for a few metres only: here the longest is 4.5 s, so that more of them leave."""
    import dataclasses

    cfg = WorldConfig(vehicles=36, ramp_share=0.5)
    planner = dataclasses.replace(cfg.planner, exit_share=1.0, max_lane_change_time=4.5)
    cfg = dataclasses.replace(cfg, planner=planner)
    world = World(build_highway(HighwayConfig()), cfg)
    chunks = list(rollout(world, np.array([5, 6]), 90.0, chunk_readouts=75))
    return {k: np.concatenate([c[1][k] for c in chunks]) for k in chunks[0][1]}, world


def _tracks(f, w):
    """Each vehicle's readouts in world ``w``: uid -> (readout indices, slot)."""
    tracks = {}
    for uid in np.unique(f["uid"][:, w][f["active"][:, w]]):
        readout, slot = np.nonzero((f["uid"][:, w] == uid) & f["active"][:, w])
        tracks[int(uid)] = (readout, slot[0])
    return tracks


def test_ramp_traffic_merges_onto_the_carriageway_and_leaves_by_the_exit(ramps):
    """Vehicles enter by the ramp, merge left off the acceleration lane before it ends, with
    the signal on, and those who leave change right into the deceleration lane and drive
    off on the exit ramp; s and d run on across each ramp's joint."""
    f, world = ramps
    cfg = HighwayConfig()
    outer = world.map_np.lanes.road_offset[world.lane_ids.index("east_accel")]
    merged = exited = 0
    for w in range(2):
        for readout, slot in _tracks(f, w).values():
            x, y = f["x"][readout, w, slot], f["y"][readout, w, slot]
            s, d = f["s"][readout, w, slot], f["d"][readout, w, slot]
            index, intent = f["lane_index"][readout, w, slot], f["intent"][readout, w, slot]
            if len(readout) > 1:
                assert np.abs(np.diff(s)).max() < 10.0 and np.abs(np.diff(d)).max() < 1.0
            on_accel = (index == -1) & (x < cfg.entrance_at + cfg.entrance_length + 5)
            if y[0] < outer - 5.0 and on_accel.any():  # came in on the ramp
                after = index[np.argmax(on_accel) :]
                if readout[-1] < len(f["x"]) - 1:  # it left the map before the end
                    assert (after == 0).any(), "left on the acceleration lane"
                if (after == 0).any():
                    merged += 1
                    crossing = np.argmax(after == 0) + np.argmax(on_accel)
                    assert intent[crossing - 2] == int(Intent.CHANGE_LANE_LEFT)
                    assert f["signal_left"][readout[crossing - 2], w, slot]
            if ((y < outer - 10.0) & (x > cfg.exit_at)).any():  # went off on the exit ramp
                exited += 1
                assert x[0] < cfg.exit_at and ((index == -1) & (x > cfg.exit_at)).any()
    assert merged >= 10 and exited >= 3, (merged, exited)
    assert world.last_collisions.tolist() == [0, 0]


@pytest.fixture(scope="module")
def plain_world():
    return World(build_highway(HighwayConfig()), WorldConfig(vehicles=2))


@pytest.mark.parametrize("blocked", [True, False])
def test_a_ramp_vehicle_stops_at_the_lane_end_or_merges_from_a_standstill(plain_world, blocked):
    """Standing 2.5 m short of the acceleration lane's end, a vehicle is held on the brake:
    with the carriageway beside it taken, that is a stop to the labels; with it free, it
    merges from the standstill (below 3 m/s only an entering vehicle starts a change)."""
    world = plain_world
    end = float(world.map_np.lanes.length[world.lane_ids.index("east_accel")])
    half = 0.5 * float(world.length.max())
    beside = {"lane": "east_0", "s": end - 2.0} if blocked else {"lane": "west_0", "s": 500.0}
    plan, _, _ = plan_tick(world, [
        {"lane": "east_accel", "s": end - half - 2.5, "speed": 0.3, "target_speed": 30.0},
        {**beside, "speed": 0.0, "target_speed": 30.0},
    ])  # fmt: skip
    assert bool(plan.hold[0]) and not bool(plan.hold[1])  # the carriageway does not end
    assert (int(plan.intent[0]) == int(Intent.STOP)) is blocked
    assert bool(plan.change.active[0]) is not blocked
    if not blocked:
        assert world.lane_ids[int(plan.lane[0])] == "east_0" and int(plan.change.direction[0]) == 1
        assert float(plan.change.abort_at[0]) > 1.0  # a merge is never given up


@pytest.mark.parametrize(("time_gap", "merges"), [(0.9, True), (0.4, False)])
def test_a_merge_takes_half_the_gap_and_no_cool_down(plain_world, time_gap, merges):
    """A merge is the route's: it takes a gap of 0.9 s to the vehicle ahead in the
    carriageway (pulling away, so that IDM's safety bound does not decide), less than the
    1.2 s a discretionary change needs, and a lane change that ended a second ago does not
    hold it back; 0.4 s it does not take."""
    world = plain_world
    _, state, table = plan_tick(world, [{"lane": "east_0", "s": 0.0}] * 2)
    speed = 25.0
    min_gap = float(state.drivers.min_gap[0]) + 1.0
    bumpers = min_gap + time_gap * speed + 0.5 * float(table.length[0] + table.length[1])
    plan, _, _ = plan_tick(world, [
        {"lane": "east_accel", "s": 300.0, "speed": speed, "target_speed": speed,
         "last_change": 49.0},
        {"lane": "east_0", "s": 300.0 + bumpers, "speed": speed + 7.0, "target_speed": 35.0,
         "last_change": -100.0},
    ])  # fmt: skip
    assert bool(plan.change.active[0]) is merges
    assert world.cfg.planner.accepted_time_gap == 1.2 > time_gap


@pytest.mark.parametrize("exiting", [True, False])
def test_only_those_bound_for_the_exit_change_into_its_lane(plain_world, exiting):
    """Beside the deceleration lane, behind a slow car: one bound for the exit changes
    right into it; another, whose gain it would be as much, does not."""
    world = plain_world
    plan, _, _ = plan_tick(world, [
        {"lane": "east_0", "s": 655.0, "speed": 20.0, "target_speed": 30.0,
         "exiting": exiting},
        {"lane": "east_0", "s": 690.0, "speed": 8.0, "target_speed": 8.0, "exiting": False},
    ])  # fmt: skip
    into_exit = world.lane_ids[int(plan.lane[0])] == "east_decel"
    assert into_exit is exiting


def test_a_vehicle_past_a_lanes_end_is_handed_on_not_taken_off(plain_world):
    """A vehicle found just past the end of the deceleration lane, where the station it
    was expected at still lay before it (braking, or on a bend's inside), is handed on to
    the exit ramp at the next tick instead of leaving the map."""
    world = plain_world
    m = world.map
    decel = world.lane_ids.index("east_decel")
    end = float(world.map_np.lanes.length[decel])
    state = world.init(0, m, 2)
    n = state.vehicles.active.shape[0]
    lane = jnp.full(n, decel)
    body, drive, (x, y, yaw) = world._place(m, state, jnp.arange(n) == 0, lane,
                                            jnp.full(n, end + 0.3), jnp.zeros(n))  # fmt: skip
    v = state.vehicles._replace(lane=lane, s=jnp.full(n, end - 0.5))
    state = state._replace(body=body, drive=drive, vehicles=v)
    once = world._sense(m, state)
    assert bool(once.vehicles.active[0]) and int(once.vehicles.lane[0]) == decel
    twice = world._sense(m, once)
    assert bool(twice.vehicles.active[0])
    assert world.lane_ids[int(twice.vehicles.lane[0])] == "ramp_out"


def test_a_vehicle_on_its_side_is_taken_off_the_map(plain_world):
    """The roads carry upright vehicles on their suspension rays: one rolled past 60° is
    taken off the map, as the CPU backend does (it would fall through the road)."""
    world = plain_world
    m = world.map
    state = world.init(0, m, 2)
    q = np.array(state.body.qpos)
    q[0, 3:7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]  # 90° of roll
    state = state._replace(body=state.body.replace(qpos=jnp.asarray(q)))
    sensed = world._sense(m, state)
    assert not bool(sensed.vehicles.active[0]) and bool(sensed.vehicles.active[1])
