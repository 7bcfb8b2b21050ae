"""The paper's "skeleton" debug view: a light top-down drawing of the world.

The HD map (pavement, markers, dividers) is drawn once into a large image; each frame crops
the window around the followed vehicle and draws the live parts on it: vehicle boxes,
traffic light states, each vehicle's planned path as dots with an arrow, and its intent.
OpenCV does the drawing, so this needs no GPU and no OpenGL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from maya_mj.traffic.intents import Intent
from maya_mj.world.hd_map import HDMap
from maya_mj.world.traffic_lights import LightState

# BGR colours.
BACKGROUND = (60, 92, 62)
PAVED = (78, 76, 74)
PAVEMENT = (58, 56, 54)
PAINT = {"white": (235, 235, 235), "yellow": (40, 200, 240)}
VEHICLE = {"car": (230, 160, 60), "suv": (200, 110, 170), "truck": (70, 140, 230)}
EGO = (60, 220, 255)
PATH = (255, 200, 80)
RISK = (0, 230, 255)  # yellow
LIGHT = {
    LightState.GREEN: (60, 220, 60),
    LightState.YELLOW: (0, 210, 255),
    LightState.RED: (40, 40, 230),
}
INTENT_ABBREVIATION = {
    Intent.LANE_KEEP: "LK",
    Intent.CHANGE_LANE_RIGHT: "LCR",
    Intent.CHANGE_LANE_LEFT: "LCL",
    Intent.DECELERATE: "DEC",
    Intent.ACCELERATE: "ACC",
    Intent.CAR_FOLLOW: "CF",
    Intent.STOP: "STOP",
}


@dataclass
class SkeletonConfig:
    width: int = 1280  # px
    height: int = 720
    pixels_per_metre: float = 6.0
    margin: float = 40.0  # m of ground drawn around the map
    labels: bool = True


@dataclass(frozen=True)
class DrawnVehicle:
    """What the view needs of a vehicle: pose, size, type, path, label."""

    uid: int
    kind: str
    x: float
    y: float
    yaw: float
    length: float
    width: float
    intent: int
    path: np.ndarray  # (K, 2) world way points
    ego: bool = False
    predicted: int | None = None  # a predictor's intent, drawn as a green arrow


class SkeletonView:
    def __init__(self, hd_map: HDMap, cfg: SkeletonConfig | None = None) -> None:
        self.cfg = cfg or SkeletonConfig()
        self.map = hd_map
        points = [p for lane in hd_map.lanes.values() for p in (lane.centre.points,)]
        allpts = np.concatenate(points + list(hd_map.paved_areas or []))
        self.origin = allpts.min(axis=0) - self.cfg.margin
        extent = allpts.max(axis=0) + self.cfg.margin - self.origin
        scale = self.cfg.pixels_per_metre
        self.size = (int(extent[1] * scale) + 1, int(extent[0] * scale) + 1)  # rows, cols
        self.base = self._draw_map()

    # -- coordinates ---------------------------------------------------------------------
    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """World metres (..., 2) to base-image pixels (x right, y down; world y is up)."""
        xy = np.asarray(xy, dtype=np.float64)
        scale = self.cfg.pixels_per_metre
        col = (xy[..., 0] - self.origin[0]) * scale
        row = self.size[0] - 1 - (xy[..., 1] - self.origin[1]) * scale
        return np.stack([col, row], axis=-1)

    def _poly(self, image: np.ndarray, polygon: np.ndarray, color, filled: bool = True) -> None:
        pts = np.round(self.to_pixels(polygon) * 4).astype(np.int32)  # 2 fractional bits
        if filled:
            cv2.fillPoly(image, [pts], color, lineType=cv2.LINE_AA, shift=2)
        else:
            cv2.polylines(image, [pts], False, color, 1, lineType=cv2.LINE_AA, shift=2)

    def _draw_map(self) -> np.ndarray:
        image = np.empty((*self.size, 3), dtype=np.uint8)
        image[:] = BACKGROUND
        for polygon in self.map.paved_areas:
            self._poly(image, polygon, PAVED)
        for polygon in self.map.road_polygons:
            self._poly(image, polygon, PAVEMENT)
        for marker in self.map.markers:
            for polygon in marker.polygons:
                self._poly(image, polygon, PAINT[marker.color])
        for divider in self.map.dividers:
            self._poly(image, divider, (30, 30, 30), filled=False)
        for prop in self.map.props:
            self._prop(image, prop)
        return image

    def _prop(self, image: np.ndarray, prop) -> None:
        x, y = prop.position
        if prop.kind == "barrier":
            c, s = math.cos(prop.yaw), math.sin(prop.yaw)
            half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * np.array(prop.size[:2])
            self._poly(
                image, np.array([x, y]) + half @ np.array([[c, s], [-s, c]]), (150, 150, 155)
            )
            return
        radius_m = 1.8 if prop.kind == "tree" else max(prop.size[0], 0.25)
        color = (40, 110, 40) if prop.kind == "tree" else (160, 160, 160)
        centre = self.to_pixels(np.array([x, y]))
        radius = max(int(radius_m * self.cfg.pixels_per_metre), 1)
        cv2.circle(image, (int(centre[0]), int(centre[1])), radius, color, -1, cv2.LINE_AA)

    # -- frames --------------------------------------------------------------------------
    def render(
        self,
        vehicles: list[DrawnVehicle],
        t: float,
        centre: tuple[float, float] | None = None,
        caption: str = "",
        risk_zones: list | None = None,
    ) -> np.ndarray:
        """One frame (BGR, ``height`` × ``width``) centred on ``centre`` (world metres)."""
        cfg = self.cfg
        if centre is None:
            ego = [v for v in vehicles if v.ego]
            centre = (
                (ego[0].x, ego[0].y)
                if ego
                else tuple(self.origin + np.array(self.size[::-1]) / cfg.pixels_per_metre / 2)
            )
        cx, cy = self.to_pixels(np.array(centre))
        col0 = int(round(cx - cfg.width / 2))
        row0 = int(round(cy - cfg.height / 2))
        frame = np.empty((cfg.height, cfg.width, 3), dtype=np.uint8)
        frame[:] = BACKGROUND
        # Copy the part of the base image that the window covers.
        r0, r1 = max(row0, 0), min(row0 + cfg.height, self.size[0])
        c0, c1 = max(col0, 0), min(col0 + cfg.width, self.size[1])
        if r0 < r1 and c0 < c1:
            frame[r0 - row0 : r1 - row0, c0 - col0 : c1 - col0] = self.base[r0:r1, c0:c1]
        offset = np.array([col0, row0], dtype=np.float64)

        def px(xy) -> np.ndarray:
            return self.to_pixels(xy) - offset

        for light in self.map.traffic_lights.values():
            p = px(np.array(light.position))
            state = light.state_at(t)
            cv2.circle(
                frame,
                (int(p[0]), int(p[1])),
                max(int(cfg.pixels_per_metre * 0.9), 3),
                LIGHT[state],
                -1,
                cv2.LINE_AA,
            )
        for v in vehicles:
            self._vehicle(frame, v, px)
        for zone in risk_zones or ():
            self._risk_zone(frame, zone, px)
        if caption:
            cv2.putText(
                frame,
                caption,
                (12, 28),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.7,
                (255, 255, 255),
                2,
                cv2.LINE_AA,
            )
        return frame

    def _vehicle(self, frame: np.ndarray, v: DrawnVehicle, px) -> None:
        scale = self.cfg.pixels_per_metre
        c, s = math.cos(v.yaw), math.sin(v.yaw)
        half = (
            np.array(
                [
                    [v.length, v.width],
                    [v.length, -v.width],
                    [-v.length, -v.width],
                    [-v.length, v.width],
                ]
            )
            / 2
        )
        corners = np.array([v.x, v.y]) + half @ np.array([[c, s], [-s, c]])
        pts = np.round(px(corners) * 4).astype(np.int32)
        color = EGO if v.ego else VEHICLE.get(v.kind, (200, 200, 200))
        cv2.fillPoly(frame, [pts], color, cv2.LINE_AA, shift=2)
        cv2.polylines(frame, [pts], True, (20, 20, 20), 1, cv2.LINE_AA, shift=2)
        if len(v.path):
            dots = px(v.path)
            for dot in dots[:-1]:
                cv2.circle(
                    frame,
                    (int(dot[0]), int(dot[1])),
                    max(int(scale * 0.25), 1),
                    PATH,
                    -1,
                    cv2.LINE_AA,
                )
            if len(dots) >= 2:
                tail, tip = dots[-2], dots[-1]
                cv2.arrowedLine(
                    frame,
                    (int(tail[0]), int(tail[1])),
                    (int(tip[0]), int(tip[1])),
                    PATH,
                    2,
                    cv2.LINE_AA,
                    tipLength=0.6,
                )
        if v.predicted is not None:
            self._intent_arrow(frame, v, px, v.predicted)
        if self.cfg.labels:
            anchor = px(np.array([v.x, v.y]))
            label = INTENT_ABBREVIATION[Intent(v.intent)]
            if v.predicted is not None:
                label += f" | {INTENT_ABBREVIATION[Intent(v.predicted)]}"
            cv2.putText(
                frame,
                label,
                (int(anchor[0]) + 8, int(anchor[1]) - 8),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.4,
                (255, 255, 255),
                1,
                cv2.LINE_AA,
            )

    def _risk_zone(self, frame: np.ndarray, zone, px) -> None:
        """A yellow warning box on the road where two predicted paths meet
        (:class:`maya_mj.bridge.online.RiskZone`)."""
        c, s = math.cos(zone.yaw), math.sin(zone.yaw)
        half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * np.array(zone.size) / 2
        corners = np.array(zone.centre) + half @ np.array([[c, s], [-s, c]])
        pts = np.round(px(corners) * 4).astype(np.int32)
        overlay = frame.copy()
        cv2.fillPoly(overlay, [pts], RISK, cv2.LINE_AA, shift=2)
        cv2.addWeighted(overlay, 0.35, frame, 0.65, 0, dst=frame)
        cv2.polylines(frame, [pts], True, RISK, 2, cv2.LINE_AA, shift=2)

    def _intent_arrow(self, frame: np.ndarray, v: DrawnVehicle, px, intent: int) -> None:
        """A green arrow for a predicted intent: ahead, bent left or right, short or long."""
        ahead = {Intent.ACCELERATE: 14.0, Intent.DECELERATE: 5.0, Intent.STOP: 2.0}.get(
            Intent(intent), 9.0
        )
        side = {Intent.CHANGE_LANE_LEFT: 3.5, Intent.CHANGE_LANE_RIGHT: -3.5}.get(
            Intent(intent), 0.0
        )
        c, s = math.cos(v.yaw), math.sin(v.yaw)
        start = np.array([v.x, v.y]) + 0.5 * v.length * np.array([c, s])
        tip = start + ahead * np.array([c, s]) + side * np.array([-s, c])
        a, b = px(start), px(tip)
        cv2.arrowedLine(
            frame,
            (int(a[0]), int(a[1])),
            (int(b[0]), int(b[1])),
            (60, 230, 60),
            2,
            cv2.LINE_AA,
            tipLength=0.35,
        )
