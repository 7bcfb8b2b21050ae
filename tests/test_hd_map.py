"""The HD map: Frenet lanes, connectivity, markers, traffic lights, JSON form, bad layouts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from maya_mj.world.hd_map import HDMap, HDMapError
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.lanes import LaneKind, Polyline, Turn
from maya_mj.world.traffic_lights import LightState
from maya_mj.world.urban import UrbanConfig, build_urban


@pytest.fixture(scope="module")
def highway() -> HDMap:
    return build_highway(HighwayConfig(curve_amplitude=20.0))


@pytest.fixture(scope="module")
def urban() -> HDMap:
    return build_urban(UrbanConfig())


def test_frenet_coordinates_round_trip_on_a_curved_lane(highway):
    lane = highway.lanes["east_1"]
    s = np.array([5.0, 250.0, 512.3, 990.0])
    d = np.array([-1.2, 0.0, 2.0, 0.7])
    s2, d2 = lane.local_coordinates(lane.position(s, d))
    assert np.allclose(s2, s, atol=0.05) and np.allclose(d2, d, atol=0.01)
    for si, di in zip(s, d, strict=True):
        x, y = lane.position(si, di)
        near = lane.centre.project_near(float(x), float(y), si + 3.0)
        assert near == pytest.approx((si, di), abs=0.05)


def test_heading_follows_the_centre_line():
    arc = np.linspace(0, math.pi / 2, 200)
    quarter = Polyline(np.stack([50 * np.sin(arc), 50 - 50 * np.cos(arc)], axis=1))
    assert quarter.length == pytest.approx(25 * math.pi, rel=1e-3)
    assert float(quarter.heading_at(quarter.length / 2)) == pytest.approx(math.pi / 4, abs=1e-3)
    assert float(quarter.curvature_at(30.0)) == pytest.approx(1 / 50, rel=0.02)


def test_highway_has_the_papers_layout(highway):
    east = [highway.lanes[f"east_{k}"] for k in range(3)]
    west = [highway.lanes[f"west_{k}"] for k in range(3)]
    assert all(lane.width == 6.5 for lane in east + west)
    assert [lane.road_offset for lane in east] == pytest.approx([-17.75, -11.25, -4.75])
    # Opposite directions: east runs along +x, west back along -x.
    assert math.cos(float(east[0].heading_at(10.0))) > 0.9
    assert math.cos(float(west[0].heading_at(10.0))) < -0.9
    assert east[0].left == "east_1" and east[1].right == "east_0" and east[2].left is None
    kinds = {lane.kind for lane in highway.lanes.values()}
    assert {LaneKind.ENTRANCE_RAMP, LaneKind.EXIT_RAMP} <= kinds
    assert highway.lanes["ramp_in"].successors == ["east_accel"]
    assert highway.lanes["east_accel"].left == "east_0"
    assert highway.lanes["east_decel"].successors == ["ramp_out"]


def test_markers_are_dashed_between_lanes_and_solid_at_the_edges(highway):
    kinds = {(m.kind, m.color) for m in highway.markers}
    assert ("dashed", "white") in kinds and ("solid", "white") in kinds
    assert ("solid", "yellow") in kinds, "the median edge"
    dashed = [m for m in highway.markers if m.kind == "dashed"]
    assert all(len(m.polygons) > 10 for m in dashed)
    assert len(highway.road_polygons) >= 31 * 6
    assert highway.boundaries and highway.dividers
    assert any(p.kind == "tree" for p in highway.props) and any(
        p.kind == "barrier" for p in highway.props
    )


def test_urban_grid_connects_every_lane_and_signals_every_approach(urban):
    assert len({lane.traffic_light for lane in urban.lanes.values() if lane.traffic_light}) == 16
    for lane in urban.lanes.values():
        for successor in lane.successors:
            assert lane.id in urban.lanes[successor].predecessors
        if lane.kind == LaneKind.DRIVING and lane.index == 0:
            assert lane.successors, f"{lane.id}: every rightmost lane leads on"
    turns = {lane.turn for lane in urban.lanes.values()}
    assert turns == {Turn.STRAIGHT, Turn.LEFT, Turn.RIGHT, Turn.U_TURN}
    lefts = [lane for lane in urban.lanes.values() if lane.turn == Turn.LEFT]
    assert lefts and all(lane.yields_to for lane in lefts), "left turns are unprotected"


def test_crossing_streets_never_have_green_together(urban):
    lights = urban.traffic_lights
    for t in np.arange(0.0, 120.0, 0.25):
        green = {
            lid.rsplit("_", 1)[1]
            for lid, light in lights.items()
            if lid.startswith("light_0_0_") and light.state_at(t) != LightState.RED
        }
        assert not ({"e", "w"} & green and {"n", "s"} & green), t


def test_a_light_cycles_through_its_phases():
    light = build_urban(UrbanConfig(green=20.0, yellow=3.0, all_red=2.0)).traffic_lights[
        "light_0_0_e"
    ]
    assert light.cycle == pytest.approx(50.0)
    assert [light.state_at(t) for t in (1.0, 21.0, 24.0, 49.0, 51.0)] == [
        LightState.GREEN,
        LightState.YELLOW,
        LightState.RED,
        LightState.RED,
        LightState.GREEN,
    ]


@pytest.mark.parametrize("name", ["highway", "urban"])
def test_the_map_survives_its_json_form(name, tmp_path, highway, urban):
    original = highway if name == "highway" else urban
    path = original.save(tmp_path / "map.json")
    data = json.loads(path.read_text())
    assert data["schema"] == "maya_mj.hd_map" and data["schema_version"] == 1
    loaded = HDMap.load(path)
    assert loaded.lanes.keys() == original.lanes.keys()
    for lane_id, lane in original.lanes.items():
        other = loaded.lanes[lane_id]
        assert np.allclose(other.centre.points, lane.centre.points, atol=1e-3)
        assert (other.left, other.right, other.successors, other.traffic_light) == (
            lane.left,
            lane.right,
            lane.successors,
            lane.traffic_light,
        )
    assert len(loaded.markers) == len(original.markers)
    assert loaded.to_json() == HDMap.from_dict(json.loads(loaded.to_json())).to_json()


def test_a_file_that_is_not_a_map_is_refused_by_name(tmp_path):
    bad = tmp_path / "notes.json"
    bad.write_text('{"hello": 1}')
    with pytest.raises(HDMapError, match="notes.json.*not an HD map"):
        HDMap.load(bad)
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(HDMapError, match="broken.json.*not JSON"):
        HDMap.load(broken)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"num_lane_left": 0}, "num_lane_left=0"),
        ({"num_lane_right": -2}, "num_lane_right=-2"),
        ({"lane_width": 9.0}, "lane_width=9.0 does not fit"),
        ({"road_length": -5.0}, "road_length=-5.0"),
        ({"exit_at": 950.0}, "exit_at=950.0"),
    ],
)
def test_a_highway_that_cannot_be_built_names_the_option(overrides, message):
    with pytest.raises(HDMapError, match=message):
        build_highway(HighwayConfig(**overrides))


def test_an_urban_grid_smaller_than_two_by_two_is_refused():
    with pytest.raises(HDMapError, match="2×2"):
        build_urban(UrbanConfig(intersections_x=1, intersections_y=2))
