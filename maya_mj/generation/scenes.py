"""The world of one episode: the preset's scene, or for ``variant=realistic`` a randomised one.

The plain presets keep the paper's defaults (6.5 m highway lanes). The realistic variant
draws, per episode, what varies on real roads and among drivers, in the ranges of
:class:`~maya_mj.generation.realism.Realism` (calibrated on real recordings): lane widths,
curvature, the speed limit of the road class, how dense the traffic is, each driver's
desired speed, headway, lane-change duration and lateral wander, aborted lane changes, and
the tracker's noise on the recorded features (not on the physics).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from maya_mj.generation.realism import MeasurementNoise, Realism, episode_noise
from maya_mj.sim import SimConfig, TrafficConfig
from maya_mj.traffic.drivers import DriverConfig
from maya_mj.traffic.planner import PlannerConfig
from maya_mj.world.hd_map import HDMap
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.registry import build_scene_map
from maya_mj.world.urban import UrbanConfig, build_urban

HIGHWAY_LIMITS = (27.8, 30.6, 33.3, 36.1)  # m/s: 100, 110, 120, 130 km/h
URBAN_LIMITS = (11.1, 13.9, 16.7, 19.4)  # 40, 50, 60, 70 km/h
# In a congested episode the places the first vehicles may start at lie 1000 *
# CONGESTED_FILL / density m apart (12.7 m at 55 a km-lane): a place a vehicle were the
# lanes endless, and their last 30-60 m hold none (331 of 438 places filled at 55).
CONGESTED_FILL = 0.7


@dataclass
class EpisodeWorld:
    hd_map: HDMap
    sim_config: SimConfig
    lane_width: float
    noise: MeasurementNoise  # on the recorded features


def episode_world(
    scene: str,
    variant: str,
    seed: int,
    density: float,
    ramp_traffic: bool = True,
    realism: Realism | None = None,
) -> EpisodeWorld:
    """``ramp_traffic=False`` keeps the highway's traffic off its ramps (no entries, no
    exits): the scope of the MJX backend, for comparing the two. ``realism`` gives the
    realistic variant's ranges (default: the calibrated ones)."""
    rng = np.random.default_rng([seed, 7])
    traffic = TrafficConfig(density=density, ramp_share=0.2 if ramp_traffic else 0.0)
    planner = PlannerConfig() if ramp_traffic else PlannerConfig(exit_share=0.0)
    if variant == "plain":
        hd_map = build_scene_map(scene)
        width = next(iter(hd_map.lanes.values())).width
        return EpisodeWorld(
            hd_map,
            SimConfig(seed=seed, traffic=traffic, planner=planner),
            width,
            MeasurementNoise(),
        )
    realism = realism or Realism()
    width = float(rng.uniform(*realism.lane_width))
    if scene == "highway":
        lanes = 3
        cfg = HighwayConfig(
            lane_width=width,
            road_width=2 * lanes * width + 2 * 1.5 + float(rng.uniform(1.0, 4.0)),
            speed_limit=float(rng.choice(HIGHWAY_LIMITS)),
            curve_amplitude=float(rng.uniform(0.0, 40.0)),
            curve_wavelength=float(rng.uniform(700.0, 1400.0)),
        )
        hd_map = build_highway(cfg)
    else:
        hd_map = build_urban(urban_config(width, realism, rng))
    traffic = TrafficConfig(
        density=density * float(rng.uniform(*realism.density_factor)),
        ramp_share=traffic.ramp_share,
        spawn_speed="flow",
    )
    if scene == "highway":
        traffic = _congested(traffic, seed, realism)
    fast, calm = realism.time_headway
    quick, slow = (
        realism.lane_change_duration if scene == "highway" else realism.urban_lane_change_duration
    )
    sim_config = SimConfig(
        seed=seed,
        traffic=traffic,
        drivers=DriverConfig(
            speed_factor=realism.speed_factor,
            time_headway=(fast, calm),
            lane_change_duration=(quick, slow),
            lateral_wander=realism.lateral_wander,
            lane_position=realism.lane_position,
            car_following=realism.car_following,
        ),
        planner=PlannerConfig(
            max_lateral_accel=(
                PlannerConfig.max_lateral_accel
                if scene == "highway"
                else realism.urban_lane_change_accel
            ),
            min_lane_change_time=3.0,
            max_lane_change_time=realism.max_lane_change_time,
            exit_share=planner.exit_share,
            lane_change_jitter=realism.lane_change_jitter,
            lane_change_abort_share=realism.lane_change_abort_share,
            wander_time=realism.wander_time,
            # In town drivers choose their lane freely (StVO §7(3)); on the highway they
            # keep right while they drive at keep_right_speed or faster.
            keep_right_bias=PlannerConfig.keep_right_bias if scene == "highway" else 0.0,
            keep_right_speed=realism.keep_right_speed,
        ),
    )
    return EpisodeWorld(hd_map, sim_config, width, episode_noise(realism, rng))


def _congested(traffic: TrafficConfig, seed: int, realism: Realism) -> TrafficConfig:
    """``traffic``, or for ``congested_share`` of the seeds a congested main road: its
    density drawn from ``congested_density`` and the first spawn's places close enough to
    hold it (:data:`CONGESTED_FILL`). Drawn from a stream of its own, so that the other
    episodes draw everything else as before."""
    draws = np.random.default_rng([seed, 8])
    if not draws.random() < realism.congested_share:
        return traffic
    density = float(draws.uniform(*realism.congested_density))
    return replace(
        traffic, density=density, spawn_spacing=congested_spacing(traffic, realism, density)
    )


def congested_spacing(
    traffic: TrafficConfig, realism: Realism, density: float | None = None
) -> float:
    """m between the first spawn's places in a congested episode of ``density`` (None:
    the densest ``realism`` draws, whose places lie closest)."""
    density = realism.congested_density[1] if density is None else density
    return min(traffic.spawn_spacing, 1000.0 * CONGESTED_FILL / density)


def urban_config(width: float, realism: Realism, rng: np.random.Generator) -> UrbanConfig:
    """A realistic episode's town: an arterial grid, its signals sometimes coordinated."""
    limit = float(rng.choice(URBAN_LIMITS))
    block = float(rng.uniform(*realism.urban_block_length))
    coordinated = rng.random() < realism.urban_coordination
    return UrbanConfig(
        lane_width=width,
        speed_limit=limit,
        block_length=block,
        approach_length=float(rng.uniform(*realism.urban_approach_length)),
        green=float(rng.uniform(*realism.urban_green)),
        # The next signal along x turns green as a platoon leaving this one at the limit
        # arrives there.
        green_wave=block / limit if coordinated else 0.0,
    )
