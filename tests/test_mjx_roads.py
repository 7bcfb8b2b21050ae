"""The MJX backend's map: its Frenet frame is the CPU's polyline geometry, in JAX."""

from __future__ import annotations

import numpy as np
import pytest

jax = pytest.importorskip("jax")

import jax.numpy as jnp  # noqa: E402

from maya_mj.backends.mjx import configure_jax, roads  # noqa: E402
from maya_mj.world.highway import HighwayConfig, build_highway  # noqa: E402
from maya_mj.world.road_tables import pack_map, shortest_segment, stack_maps  # noqa: E402

configure_jax()

BENDY = HighwayConfig(lane_width=3.6, road_width=30.0, curve_amplitude=40.0, curve_wavelength=700.0)


@pytest.fixture(scope="module")
def bendy():
    hd_map = build_highway(BENDY)
    return hd_map, jax.tree.map(jnp.asarray, pack_map(hd_map))


def test_the_frenet_frame_is_the_cpu_polylines_to_rounding(bendy):
    """Projection near a hint, position, heading and curvature on the realistic highway's
    tightest bend agree with :class:`Polyline`'s on both carriageways, past the ends too."""
    hd_map, m = bendy
    rng = np.random.default_rng(0)
    segments = roads.window_segments(6.0, shortest_segment(m))
    for index, name in enumerate(["east", "west"]):
        line = hd_map.roads[name].reference
        s = rng.uniform(-5.0, line.length + 5.0, 300)
        e = rng.uniform(-12.0, 12.0, 300)
        xy = line.position(s, e)
        hint = s + rng.uniform(-4.0, 4.0, 300)

        def near(x, y, h, r=index):
            return roads.project_near(m.roads, r, x, y, h, 6.0, segments)

        got_s, got_e = jax.jit(jax.vmap(near))(xy[:, 0], xy[:, 1], hint)
        want = np.array(
            [line.project_near(x, y, h, 6.0) for (x, y), h in zip(xy, hint, strict=True)]
        )
        np.testing.assert_allclose(got_s, want[:, 0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(got_e, want[:, 1], rtol=0, atol=1e-9)
        x, y = jax.vmap(lambda a, b, r=index: roads.position(m.roads, r, a, b))(s, e)
        np.testing.assert_allclose(np.stack([x, y], 1), xy, rtol=0, atol=1e-9)
        heading = jax.vmap(lambda a, r=index: roads.heading(m.roads, r, a))(s)
        np.testing.assert_allclose(heading, line.heading_at(s), rtol=0, atol=1e-12)
        bend = jax.vmap(lambda a, r=index: roads.curvature(m.roads, r, a, 0.0))(s)
        want_bend = [line.curvature_near(a) for a in s]
        np.testing.assert_allclose(bend, want_bend, rtol=0, atol=1e-12)
        assert np.abs(want_bend).max() > 2e-3  # it is a bend


def test_a_lane_bends_as_its_own_centre_line(bendy):
    """The lane's curvature, from its road's and its offset, is the CPU lane's own."""
    hd_map, m = bendy
    lane = hd_map.lanes["east_2"]  # the innermost, furthest from the reference line
    reference = hd_map.roads["east"].reference
    s = np.linspace(50.0, reference.length - 50.0, 200)
    bend = jax.vmap(lambda a: roads.curvature(m.roads, 0, a, lane.road_offset))(s)
    on_lane = [
        lane.centre.project_near(*reference.position(a, lane.road_offset), a, 10.0)[0] for a in s
    ]
    want = np.array([lane.centre.curvature_near(a) for a in on_lane])
    assert np.abs(bend - want).max() < 0.05 * np.abs(want).max()


def test_maps_of_one_scene_stack_and_other_layouts_are_refused():
    straight = pack_map(build_highway(HighwayConfig(lane_width=3.5, road_width=30.0)), 501, 1200)
    bent = pack_map(build_highway(BENDY), 501, 1200)
    stacked = stack_maps([straight, bent])
    # Two carriageways and the two ramps' roads; six lanes, four of the ramps'.
    assert stacked.roads.points.shape == (2, 4, 501, 2)
    assert stacked.lanes.width.tolist() == [[3.5] * 10, [3.6] * 10]
    with pytest.raises(ValueError, match="more than points=400"):
        pack_map(build_highway(BENDY), 400)
    # A lane that does not run at its offset from its road's line is refused by name.
    skewed = build_highway(BENDY)
    skewed.lanes["east_1"].road_offset += 1.0
    with pytest.raises(ValueError, match=r"lane 'east_1' strays 1.00 m from its road's"):
        pack_map(skewed)


def test_the_ramps_are_roads_of_their_own_that_lead_onto_the_carriageway():
    """Each ramp is a road whose lane is its reference line; the acceleration and
    deceleration lanes lie on the carriageway over their stations; the lanes are joined
    as the HD map joins them, and the dataset's d runs on from the ramp onto its lane."""
    from maya_mj.world.road_tables import MAIN_ENTRY, NO_ENTRY, RAMP_ENTRY, traffic_lanes

    cfg = HighwayConfig()
    hd_map = build_highway(cfg)
    ids = [lane.id for lane in traffic_lanes(hd_map)]
    assert ids[:6] == ["east_0", "east_1", "east_2", "west_0", "west_1", "west_2"]
    k = {name: ids.index(name) for name in ids}
    lanes = pack_map(hd_map).lanes
    ramp_in, accel, decel, ramp_out = (k[n] for n in ("ramp_in", "east_accel", "east_decel",
                                                     "ramp_out"))  # fmt: skip
    assert lanes.successor[ramp_in] == accel and lanes.predecessor[accel] == ramp_in
    assert lanes.successor[decel] == ramp_out and lanes.successor[k["east_0"]] == -1
    assert lanes.road[ramp_in] not in (lanes.road[k["east_0"]], lanes.road[ramp_out])
    assert lanes.road[accel] == lanes.road[decel] == lanes.road[k["east_0"]]
    assert lanes.road_offset[ramp_in] == 0.0
    assert (
        lanes.recorded_offset[ramp_in]
        == lanes.road_offset[accel]
        == hd_map.lanes["east_accel"].road_offset
    )
    assert (lanes.start[accel], lanes.length[accel]) == (
        cfg.entrance_at, cfg.entrance_at + cfg.entrance_length
    )  # fmt: skip
    assert lanes.left_lane[accel] == k["east_0"] and lanes.right_lane[k["east_0"]] == decel
    assert lanes.exit_lane[k["east_2"]] == decel and lanes.exit_lane[k["west_0"]] == -1
    assert lanes.entry[ramp_in] == RAMP_ENTRY and lanes.entry[k["west_2"]] == MAIN_ENTRY
    assert lanes.entry[accel] == NO_ENTRY
    assert lanes.sink[ramp_out] and lanes.sink[k["east_0"]] and not lanes.sink[accel]


def test_a_saved_and_loaded_highway_packs_as_the_built_one(tmp_path):
    """The ramps are told by their geometry (a lane that is its road's line), not by the
    object: a map loaded from its file holds two equal lines, not one."""
    from maya_mj.world.hd_map import HDMap

    built = build_highway(BENDY)
    built.save(tmp_path / "highway.json")
    loaded = pack_map(HDMap.load(tmp_path / "highway.json"))
    for name, values in pack_map(built).lanes._asdict().items():
        # The file keeps way points to the millimetre.
        np.testing.assert_allclose(getattr(loaded.lanes, name), values, atol=5e-3, err_msg=name)
