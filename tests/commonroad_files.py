"""Tiny CommonRoad 2020a scenarios that tests write themselves: a straight two-lane road
along x, and vehicles with scripted motion."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

LANE_WIDTH = 3.5
ROAD_LENGTH = 800.0


@dataclass
class Vehicle:
    vehicle_id: int
    x: np.ndarray
    y: np.ndarray  # the right lane's centre is y = 0, the left lane's y = LANE_WIDTH
    speed: np.ndarray
    first_step: int = 0  # the time step of its first state


def quintic_lane_change(
    times: np.ndarray, start: float, duration: float, width: float = LANE_WIDTH
) -> np.ndarray:
    """Lateral offset of a quintic lane change of ``width`` from ``start`` over ``duration``."""
    tau = np.clip((times - start) / duration, 0.0, 1.0)
    return width * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)


def _points(xs, ys) -> str:
    return "".join(
        f"<point><x>{x:.4f}</x><y>{y:.4f}</y></point>" for x, y in zip(xs, ys, strict=True)
    )


def _lanelet(
    lanelet_id: int,
    y_right: float,
    extra: str,
    successor: int | None = None,
    origin: tuple[float, float] = (0.0, 0.0),
    span: tuple[float, float] = (0.0, ROAD_LENGTH),
    predecessor: int | None = None,
) -> str:
    xs = np.linspace(*span, 9) + origin[0]
    left = _points(xs, np.full_like(xs, y_right + LANE_WIDTH + origin[1]))
    right = _points(xs, np.full_like(xs, y_right + origin[1]))
    links = f'<predecessor ref="{predecessor}"/>' if predecessor is not None else ""
    links += f'<successor ref="{successor}"/>' if successor is not None else ""
    return (
        f'<lanelet id="{lanelet_id}"><leftBound>{left}</leftBound>'
        f"<rightBound>{right}</rightBound>{links}{extra}"
        "<laneletType>highway</laneletType></lanelet>"
    )


def _state(
    tag: str, step: int, x: float, y: float, yaw: float, speed: float, orientation: bool = True
) -> str:
    heading = f"<orientation><exact>{yaw:.5f}</exact></orientation>" if orientation else ""
    return (
        f"<{tag}><time><exact>{step}</exact></time>"
        f"<position><point><x>{x:.4f}</x><y>{y:.4f}</y></point></position>"
        f"{heading}<velocity><exact>{speed:.4f}</exact></velocity></{tag}>"
    )


def _obstacle(
    vehicle: Vehicle,
    dt: float,
    origin: tuple[float, float] = (0.0, 0.0),
    orientation: bool = True,
) -> str:
    # Heading from the motion, as a tracker would give it.
    yaw = np.arctan2(np.gradient(vehicle.y), np.gradient(vehicle.x))
    states = [
        _state(
            "initialState" if k == 0 else "state",
            vehicle.first_step + k,
            vehicle.x[k] + origin[0],
            vehicle.y[k] + origin[1],
            yaw[k],
            vehicle.speed[k],
            orientation,
        )
        for k in range(len(vehicle.x))
    ]
    return (
        f'<dynamicObstacle id="{vehicle.vehicle_id}"><type>car</type>'
        "<shape><rectangle><length>4.5</length><width>1.8</width></rectangle></shape>"
        f"{states[0]}<trajectory>{''.join(states[1:])}</trajectory></dynamicObstacle>"
    )


def write_scenario(
    path: Path,
    vehicles: list[Vehicle],
    dt: float = 0.1,
    benchmark_id: str = "ZAM_Test-1_1_T-1",
    missing_successor: bool = False,
    origin: tuple[float, float] = (0.0, 0.0),
    orientation: bool = True,
    left_named_by: str = "both",
    stub: bool = False,
) -> Path:
    """A two-lane road (lanelet 1 on the right, 2 on the left, same direction) with
    ``vehicles``; positions are given with the right lane's centre at y = 0. ``origin``
    moves everything in the file, as files of one recording in frames of their own do.
    ``orientation=False`` leaves the states' orientation out; ``left_named_by`` says which
    lanelet names the other its neighbour: "both", "right" (only 1 names 2) or "left".
    ``stub`` ends lanelet 1 halfway, at a lanelet of no length (3) that leads on to the
    right lane's second half (4), as converted maps have them where roads join."""
    half = ROAD_LENGTH / 2
    neighbour = '<adjacentLeft ref="2" drivingDir="same"/>' if left_named_by != "left" else ""
    lanes = _lanelet(
        1,
        -LANE_WIDTH / 2,
        neighbour,
        successor=99 if missing_successor else (3 if stub else None),
        origin=origin,
        span=(0.0, half) if stub else (0.0, ROAD_LENGTH),
    )
    if stub:
        lanes += _lanelet(3, -LANE_WIDTH / 2, "", 4, origin, (half, half), predecessor=1)
        lanes += _lanelet(4, -LANE_WIDTH / 2, neighbour, None, origin, (half, ROAD_LENGTH), 3)
    lanes += _lanelet(
        2,
        LANE_WIDTH / 2,
        '<adjacentRight ref="1" drivingDir="same"/>' if left_named_by != "right" else "",
        origin=origin,
    )
    obstacles = "".join(_obstacle(v, dt, origin, orientation) for v in vehicles)
    path.write_text(
        "<?xml version='1.0' encoding='UTF-8'?>"
        f'<commonRoad timeStepSize="{dt}" commonRoadVersion="2020a" author="test" '
        f'affiliation="test" source="test" benchmarkID="{benchmark_id}" date="2026-12-16">'
        "<location><geoNameId>-999</geoNameId><gpsLatitude>0</gpsLatitude>"
        "<gpsLongitude>0</gpsLongitude></location><scenarioTags/>"
        f"{lanes}{obstacles}</commonRoad>"
    )
    return path


def straight_vehicle(
    vehicle_id: int, seconds: float, dt: float = 0.1, speed: float = 20.0, y=0.0, x0=10.0
) -> Vehicle:
    times = np.arange(0.0, seconds + 1e-9, dt)
    ys = y(times) if callable(y) else np.full_like(times, y)
    return Vehicle(vehicle_id, x0 + speed * times, ys, np.full_like(times, speed))
