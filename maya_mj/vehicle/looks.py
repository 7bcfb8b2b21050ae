"""What a vehicle looks like: its body meshes, lamps and wheels, built into the MJCF.

The body is generated at build time from the chassis's size and style, with no downloads:
a side profile per style (hood, windscreen, roof, rear window, boot) extruded across the
width, the greenhouse narrower than the body below it, cut into convex pieces so that the
wheels show through their arches. Bumpers, a roof panel and the pillars are painted boxes;
the lamps are boxes that :mod:`maya_mj.render.dressing` lights in the views (brake lights
with the brake, turn signals blinking), and the wheels get a hub and spokes so that a view
can show them spin. Every piece lies inside the vehicle's collision box, so the
ground-truth boxes (the body's bounding box) do not change.

Profiles are polygons in ``(u, h)``: ``u`` along the body from its rear (0) to its front
(1), ``h`` from the body's floor (0) to its roof (1). Each is convex and counter-clockwise.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from maya_mj.vehicle.params import VehicleParams

Polygon = Sequence[tuple[float, float]]

GLASS = (0.08, 0.1, 0.13, 1.0)
RUBBER = (0.04, 0.04, 0.04, 1.0)
RIM = (0.62, 0.63, 0.66, 1.0)
TRIM = (0.1, 0.1, 0.11, 1.0)
CARGO = (0.95, 0.95, 0.95, 1.0)
# Body colours and, in per cent, roughly their shares of the world's new cars in the early
# 2020s (the BASF and Axalta colour reports: white, black, grey, silver, blue, red, others).
PAINTS = (
    ((0.92, 0.92, 0.9, 1.0), 35),
    ((0.06, 0.06, 0.07, 1.0), 19),
    ((0.4, 0.41, 0.43, 1.0), 17),
    ((0.7, 0.71, 0.73, 1.0), 9),
    ((0.12, 0.27, 0.6, 1.0), 8),
    ((0.62, 0.08, 0.07, 1.0), 7),
    ((0.45, 0.38, 0.27, 1.0), 3),
    ((0.15, 0.33, 0.2, 1.0), 2),
)


def paint(vehicle: str) -> tuple[float, float, float, float]:
    """The body colour of the vehicle called ``vehicle``: drawn from the market's shares by
    a hash of the name, so a vehicle keeps its colour from run to run."""
    ticket = zlib.crc32(vehicle.encode()) % sum(share for _, share in PAINTS)
    for rgba, share in PAINTS[:-1]:
        if ticket < share:
            return rgba
        ticket -= share
    return PAINTS[-1][0]


# Collision-free geoms live in group 1 (visual); collision geoms in group 0.
VISUAL_GROUP = 1


@dataclass(frozen=True)
class BodyStyle:
    """A style's side profile: the painted body below the belt line and the greenhouse."""

    lower: Polygon
    greenhouse: Polygon  # from the windscreen's foot and top; its top (h 0.985) under the roof
    roof: tuple[float, float]  # (u rear, u front) of the roof panel
    pillars: tuple[float, ...]  # u of the B (and C) pillars
    glass_width: tuple[float, float]  # greenhouse width over the body's, at belt and roof
    lamp_height: float  # h of the head and tail lamps


STYLES = {
    "sedan": BodyStyle(
        lower=[
            (1.0, 0.0),
            (1.0, 0.38),
            (0.98, 0.48),
            (0.70, 0.55),
            (0.22, 0.57),
            (0.02, 0.52),
            (0.0, 0.40),
            (0.0, 0.0),
        ],
        greenhouse=[
            (0.72, 0.52),
            (0.52, 0.95),
            (0.47, 0.985),
            (0.31, 0.985),
            (0.27, 0.95),
            (0.16, 0.54),
        ],
        roof=(0.30, 0.49),
        pillars=(0.43,),
        glass_width=(0.92, 0.78),
        lamp_height=0.42,
    ),
    "suv": BodyStyle(
        lower=[
            (1.0, 0.0),
            (1.0, 0.42),
            (0.98, 0.54),
            (0.78, 0.60),
            (0.03, 0.62),
            (0.0, 0.55),
            (0.0, 0.0),
        ],
        greenhouse=[
            (0.79, 0.58),
            (0.60, 0.96),
            (0.56, 0.985),
            (0.06, 0.985),
            (0.03, 0.95),
            (0.015, 0.58),
        ],
        roof=(0.05, 0.58),
        pillars=(0.45, 0.22),
        glass_width=(0.94, 0.84),
        lamp_height=0.48,
    ),
}


def clip(polygon: Polygon, axis: int, value: float, keep_above: bool) -> list[tuple[float, float]]:
    """The convex ``polygon`` cut by the line ``point[axis] = value``, keeping one side
    (one pass of Sutherland-Hodgman)."""
    out: list[tuple[float, float]] = []
    n = len(polygon)
    for i in range(n):
        a, b = polygon[i], polygon[(i + 1) % n]
        inside_a = (a[axis] >= value) if keep_above else (a[axis] <= value)
        inside_b = (b[axis] >= value) if keep_above else (b[axis] <= value)
        if inside_a:
            out.append(a)
        if inside_a != inside_b:
            t = (value - a[axis]) / (b[axis] - a[axis])
            out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    return out


def prism(
    polygon: Polygon, x: tuple[float, float], z: tuple[float, float], width: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """A closed mesh (vertices (N, 3), faces (M, 3)) of ``polygon`` extruded across y.

    ``x`` and ``z`` map ``u`` and ``h`` from [0, 1] to the chassis frame; the half-width
    runs from ``width[0]`` at ``h = 0`` to ``width[1]`` at ``h = 1``. Faces wind
    counter-clockwise seen from outside (MuJoCo's convention): the polygon is convex, so a
    face whose normal points towards the prism's centre is turned round.
    """
    points = np.asarray(polygon, dtype=np.float64)
    n = len(points)
    px = x[0] + points[:, 0] * (x[1] - x[0])
    pz = z[0] + points[:, 1] * (z[1] - z[0])
    half = width[0] + points[:, 1] * (width[1] - width[0])
    vertices = np.concatenate([np.stack([px, half, pz], axis=1), np.stack([px, -half, pz], axis=1)])
    faces = [(0, i, i + 1) for i in range(1, n - 1)]  # left side, a fan
    faces += [(n, n + i + 1, n + i) for i in range(1, n - 1)]  # right side
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, n + i, n + j), (i, n + j, j)]
    faces_array = np.asarray(faces, dtype=np.int32)
    centre = vertices.mean(axis=0)
    a, b, c = (vertices[faces_array[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    inward = np.einsum("ij,ij->i", normal, (a + b + c) / 3.0 - centre) < 0.0
    faces_array[inward] = faces_array[inward][:, ::-1]
    return vertices, faces_array


def _geom(body: mujoco.MjsBody, name: str, rgba: Sequence[float], **attrs) -> mujoco.MjsGeom:
    """A visual geom: drawn and seen by rays (LIDAR), but not part of collisions."""
    return body.add_geom(
        name=name,
        rgba=list(rgba),
        contype=0,
        conaffinity=0,
        group=VISUAL_GROUP,
        mass=0.0,
        **attrs,
    )


def box(
    body: mujoco.MjsBody,
    name: str,
    low: Sequence[float],
    high: Sequence[float],
    rgba: Sequence[float],
) -> mujoco.MjsGeom:
    """A visual box between the corners ``low`` and ``high`` (chassis frame)."""
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    return _geom(
        body,
        name,
        rgba,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list((high - low) / 2),
        pos=list((high + low) / 2),
    )


def _mesh(
    spec: mujoco.MjSpec,
    body: mujoco.MjsBody,
    name: str,
    mesh: tuple[np.ndarray, np.ndarray],
    rgba: Sequence[float],
) -> None:
    """A mesh geom ``name`` on ``body``; vehicles whose meshes are the same share one asset,
    named after a digest of its vertices."""
    vertices, faces = mesh
    digest = zlib.crc32(np.ascontiguousarray(vertices).tobytes()) & 0xFFFFFFFF
    asset = f"{name}_{digest:08x}"
    if spec.mesh(asset) is None:
        spec.add_mesh(
            name=asset, uservert=vertices.ravel().tolist(), userface=faces.ravel().tolist()
        )
    _geom(body, f"{body.name}/{name}", rgba, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=asset)


@dataclass(frozen=True)
class BodyFrame:
    """Where the body's profile lies in the chassis frame (z = 0 at the centre of mass)."""

    rear: float
    front: float
    floor: float
    roof: float
    half_width: float

    def z(self, h: float) -> float:
        return self.floor + h * (self.roof - self.floor)


def body_frame(p: VehicleParams) -> BodyFrame:
    """The vehicle's collision box as a :class:`BodyFrame` (the overhangs split the length
    beyond the axles; the floor is the ground clearance)."""
    c, g = p.chassis, p.geometry
    floor = 0.55 * p.wheels.radius - c.com_height
    overhang = (c.length - g.wheelbase) / 2
    front = g.front_axle + overhang
    return BodyFrame(front - c.length, front, floor, floor + c.height, c.width / 2)


def _lower_pieces(
    style: BodyStyle, p: VehicleParams, frame: BodyFrame, x: tuple[float, float]
) -> list[Polygon]:
    """The painted body below the belt line, cut into convex pieces around the wheel
    arches (``x``: where the profile's ends lie): the arches are open below the fender line
    so that the wheels show."""
    r = p.wheels.radius
    gap = 0.06
    axles = sorted(mx for mx, _ in p.wheel_mounts()[::2])
    span = x[1] - x[0]
    arch_top = (2.0 * r + 0.03 - (frame.floor + p.chassis.com_height)) / (frame.roof - frame.floor)
    cuts = []
    for axle in axles:
        cuts.append(((axle - r - gap - x[0]) / span, (axle + r + gap - x[0]) / span))
    pieces: list[Polygon] = []
    start = 0.0
    for low, high in cuts:
        pieces.append(clip(clip(style.lower, 0, start, True), 0, low, False))
        arch = clip(clip(style.lower, 0, low, True), 0, high, False)
        pieces.append(clip(arch, 1, arch_top, True))
        start = high
    pieces.append(clip(style.lower, 0, start, True))
    return [piece for piece in pieces if len(piece) >= 3]


def dash_mount(vehicle: str) -> str:
    """The site at the middle of the vehicle's windscreen, outside the glass: where the
    cameras are mounted."""
    return f"{vehicle}/dash_mount"


def add_body(
    spec: mujoco.MjSpec, body: mujoco.MjsBody, name: str, p: VehicleParams, paint: Sequence[float]
) -> None:
    """The visual body of ``p``'s style on ``body`` (the chassis; ``name`` the vehicle's)."""
    frame = body_frame(p)
    if p.chassis.style == "box_truck":
        _truck_body(body, name, frame, paint)
    else:
        _car_body(spec, body, name, p, frame, paint)
    _lamps(body, name, frame, STYLES.get(p.chassis.style))


def _car_body(
    spec: mujoco.MjSpec,
    body: mujoco.MjsBody,
    name: str,
    p: VehicleParams,
    frame: BodyFrame,
    paint: Sequence[float],
) -> None:
    style = STYLES[p.chassis.style]
    inset = 0.03  # m the shell keeps from the box's ends, for the bumpers and lamps
    x = (frame.rear + inset, frame.front - inset)
    z = (frame.floor, frame.roof)
    w = frame.half_width

    def shell_x(u: float) -> float:
        return x[0] + u * (x[1] - x[0])

    for k, piece in enumerate(_lower_pieces(style, p, frame, x)):
        _mesh(spec, body, f"body{k}", prism(piece, x, z, (w - 0.01, w - 0.01)), paint)
    glass = (w * style.glass_width[0], w * style.glass_width[1])
    # The greenhouse starts at the windscreen's foot, then its top: the cameras' mount is
    # half way up it, on the glass.
    (u0, h0), (u1, h1) = style.greenhouse[0], style.greenhouse[1]
    um, hm = (u0 + u1) / 2, (h0 + h1) / 2
    body.add_site(name=dash_mount(name), pos=[shell_x(um), 0.0, frame.z(hm)],
                  size=[0.03, 0, 0], group=VISUAL_GROUP + 2)  # fmt: skip
    _mesh(spec, body, "greenhouse", prism(style.greenhouse, x, z, glass), GLASS)
    roof_w = glass[1] + 0.005
    box(
        body,
        f"{name}/roof",
        (shell_x(style.roof[0]), -roof_w, frame.z(0.975)),
        (shell_x(style.roof[1]), roof_w, frame.roof),
        paint,
    )
    for k, u in enumerate(style.pillars):
        pillar_w = glass[0] + 0.005
        box(
            body,
            f"{name}/pillar{k}",
            (shell_x(u) - 0.04, -pillar_w, frame.z(0.55)),
            (shell_x(u) + 0.04, pillar_w, frame.z(0.985)),
            paint,
        )
    for end, sign in (("front", 1.0), ("rear", -1.0)):
        edge = frame.front if sign > 0 else frame.rear
        inner = edge - sign * 0.12
        box(
            body,
            f"{name}/bumper_{end}",
            (min(edge, inner), -w * 0.97, frame.z(0.05)),
            (max(edge, inner), w * 0.97, frame.z(0.2)),
            TRIM,
        )


def _truck_body(body: mujoco.MjsBody, name: str, frame: BodyFrame, paint: Sequence[float]) -> None:
    """A cab-over box truck: chassis frame, cab with a glass band and a sloped top, cargo box."""
    w = frame.half_width
    length = frame.front - frame.rear
    frame_top = frame.floor + 0.5
    box(
        body,
        f"{name}/frame",
        (frame.rear, -0.5 * w, frame.floor),
        (frame.front, 0.5 * w, frame_top),
        TRIM,
    )
    cab_rear = frame.front - 0.25 * length
    cab_top = frame.floor + 0.8 * (frame.roof - frame.floor)
    box(
        body,
        f"{name}/cab",
        (cab_rear, -w, frame_top),
        (frame.front - 0.02, w, cab_top - 0.6),
        paint,
    )
    box(
        body,
        f"{name}/windscreen",
        (cab_rear + 0.1, -0.97 * w, cab_top - 0.6),
        (frame.front - 0.05, 0.97 * w, cab_top - 0.12),
        GLASS,
    )
    body.add_site(name=dash_mount(name), pos=[frame.front - 0.05, 0.0, cab_top - 0.36],
                  size=[0.03, 0, 0], group=VISUAL_GROUP + 2)  # fmt: skip
    box(
        body,
        f"{name}/cab_roof",
        (cab_rear, -w, cab_top - 0.12),
        (frame.front - 0.08, w, cab_top),
        paint,
    )
    box(body, f"{name}/cargo", (frame.rear, -w, frame_top), (cab_rear - 0.15, w, frame.roof), CARGO)
    box(
        body,
        f"{name}/bumper_front",
        (frame.front - 0.1, -w * 0.97, frame.floor),
        (frame.front, w * 0.97, frame.floor + 0.25),
        TRIM,
    )
    box(
        body,
        f"{name}/bumper_rear",
        (frame.rear, -w * 0.97, frame.floor),
        (frame.rear + 0.1, w * 0.97, frame.floor + 0.18),
        TRIM,
    )


# Lamp name -> (face, side of the centre line, colour when dark). ``dressing`` lights them.
LAMPS = {
    "head_left": ("front", 1.0, (0.85, 0.85, 0.8, 1.0)),
    "head_right": ("front", -1.0, (0.85, 0.85, 0.8, 1.0)),
    "signal_front_left": ("front", 1.0, (0.45, 0.28, 0.05, 1.0)),
    "signal_front_right": ("front", -1.0, (0.45, 0.28, 0.05, 1.0)),
    "brake_left": ("rear", 1.0, (0.35, 0.02, 0.02, 1.0)),
    "brake_right": ("rear", -1.0, (0.35, 0.02, 0.02, 1.0)),
    "signal_rear_left": ("rear", 1.0, (0.45, 0.28, 0.05, 1.0)),
    "signal_rear_right": ("rear", -1.0, (0.45, 0.28, 0.05, 1.0)),
}


def lamp_geom(vehicle: str, lamp: str) -> str:
    return f"{vehicle}/lamp_{lamp}"


def _lamps(body: mujoco.MjsBody, name: str, frame: BodyFrame, style: BodyStyle | None) -> None:
    """Head, brake and signal lamps on the front and rear faces, just inside the box."""
    h = style.lamp_height if style is not None else 0.12
    w = frame.half_width
    depth = 0.04
    for lamp, (face, side, rgba) in LAMPS.items():
        edge = frame.front if face == "front" else frame.rear
        inner = edge - depth if face == "front" else edge + depth
        signal = lamp.startswith("signal")
        outer_y, inner_y = (w * 0.97, w * 0.8) if signal else (w * 0.78, w * 0.5)
        # The truck's lamps sit on the cab's and the box's faces, above the chassis frame.
        z0 = frame.z(h) if style is not None else frame.floor + 0.6
        ys = sorted((side * outer_y, side * inner_y))
        box(
            body,
            lamp_geom(name, lamp),
            (min(edge, inner), ys[0], z0),
            (max(edge, inner), ys[1], z0 + 0.09),
            rgba,
        )


# A wheel's parts: the tyre, the hub and two spokes across it, whose turning shows the spin.
WHEEL_PARTS = ("tyre", "hub", "spoke0", "spoke1")


def is_detail(geom: str) -> bool:
    """Whether the geom called ``geom`` is a detail that changes no ray's hit by much: the
    hubs and spokes, at most 8 mm proud of the tyre's faces, and the lamps, 4 cm deep on the
    body's faces. The LIDAR skips them (a quarter of a vehicle's geoms) and still hits the
    tyre and the body."""
    part = geom.rsplit("/", 1)[-1]
    return part in WHEEL_PARTS[1:] or part.startswith("lamp_")


def add_wheel_parts(
    body: mujoco.MjsBody, name: str, p: VehicleParams, pos: Sequence[float]
) -> None:
    """A wheel centred at ``pos``, its axle across the vehicle: tyre, hub and spokes. The
    tyre is named ``name``; the others ``name/<part>``."""
    r, width = p.wheels.radius, p.wheels.width
    across = [math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0]  # a cylinder's z axis along y
    _geom(
        body,
        name,
        RUBBER,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[r, width / 2, 0.0],
        pos=list(pos),
        quat=across,
    )
    _geom(
        body,
        f"{name}/hub",
        RIM,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.62 * r, width / 2 + 0.004, 0.0],
        pos=list(pos),
        quat=across,
    )
    for k, angle in enumerate((0.0, math.pi / 2)):
        quat = [math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0]
        _geom(
            body,
            f"{name}/spoke{k}",
            TRIM,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.6 * r, width / 2 + 0.008, 0.06 * r],
            pos=list(pos),
            quat=quat,
        )
