"""The vehicles' live looks in a rendered scene: wheels that steer, spring and spin, and lamps
that light.

The wheels and lamps are visual geoms fixed to the chassis in the model, so the physics, the
LIDAR's copy of the model and the ground-truth boxes never see them move. After
``mjv_updateScene`` has placed them, :class:`VehicleDressing` moves each wheel's geoms in the
scene to the wheel's pose of the moment (its road-wheel angle, its suspension's stroke and
the turns it has rolled) and lights the lamps from the controls: the brake lights with the
brake, the turn signals blinking at 1.5 Hz (UN ECE R48 asks for 90 ± 30 flashes a minute),
the head lamps as daytime running lights. Drivers read those lamps to guess an intention, so
the cameras must show them.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from maya_mj.vehicle.looks import LAMPS, WHEEL_PARTS, lamp_geom
from maya_mj.vehicle.mjcf import WHEEL_NAMES

if TYPE_CHECKING:
    from maya_mj.vehicle.fleet import Fleet

BLINK_HZ = 1.5
BRAKE_LIT_ABOVE = 0.02  # of the pedal
# Beyond these distances from the camera a wheel is a few pixels tall at camera resolutions
# and a lamp a pixel or two, so the scene keeps them as the model has them: the dressing is
# Python work per geom, and a scene holds a highway's worth of vehicles.
WHEEL_RANGE = 60.0  # m
LAMP_RANGE = 250.0  # m
LIT = {
    "head": ((1.0, 1.0, 0.92, 1.0), 0.6),
    "brake": ((1.0, 0.06, 0.04, 1.0), 1.0),
    "signal": ((1.0, 0.62, 0.05, 1.0), 1.0),
}


def _part_name(vehicle: str, wheel: str, part: str) -> str:
    tyre = f"{vehicle}/wheel_{wheel}"
    return tyre if part == "tyre" else f"{tyre}/{part}"


class VehicleDressing:
    """Moves the wheels and lights the lamps of ``fleet``'s vehicles in a scene, in place.

    ``model`` is the drawn model whose geoms the scenes hold and ``body_id`` the vehicles'
    chassis in it (the fleet's own by default; a traffic scene draws ``scene.model`` while
    its fleet steps ``scene.physics``).
    """

    def __init__(
        self,
        fleet: Fleet,
        model: mujoco.MjModel | None = None,
        body_id: np.ndarray | None = None,
    ) -> None:
        self.fleet = fleet
        model = fleet.model if model is None else model
        self.body_id = fleet.body_id if body_id is None else np.asarray(body_id)
        geom_id = {model.geom(g).name: g for g in range(model.ngeom)}
        parts, vehicle, wheel, offset, rotation = [], [], [], [], []
        for v, name in enumerate(fleet.names):
            for w, wheel_name in enumerate(WHEEL_NAMES):
                tyre = geom_id.get(_part_name(name, wheel_name, "tyre"))
                if tyre is None:
                    continue  # a vehicle built without wheel shapes
                for part in WHEEL_PARTS:
                    g = geom_id.get(_part_name(name, wheel_name, part))
                    if g is None:
                        continue
                    mat = np.zeros(9)
                    mujoco.mju_quat2Mat(mat, model.geom_quat[g])
                    parts.append(g)
                    vehicle.append(v)
                    wheel.append(w)
                    offset.append(model.geom_pos[g] - model.geom_pos[tyre])
                    rotation.append(mat.reshape(3, 3))
        self.part_geom = np.asarray(parts, dtype=np.int64)
        self.part_vehicle = np.asarray(vehicle, dtype=np.int64)
        self.part_wheel = np.asarray(wheel, dtype=np.int64)
        self.part_offset = np.asarray(offset, dtype=np.float64).reshape(-1, 3)
        self.part_rotation = np.asarray(rotation, dtype=np.float64).reshape(-1, 3, 3)
        # Each wheel's centre in the chassis frame at full droop; the stroke lifts it.
        self.mounts = np.zeros((len(fleet.names), 4, 3))
        self.travel = np.zeros(len(fleet.names))
        for v, p in enumerate(fleet.params):
            for w, (mx, my) in enumerate(p.wheel_mounts()):
                self.mounts[v, w] = (mx, my, p.suspension_top() - p.suspension.travel)
            self.travel[v] = p.suspension.travel
        # Each lamp geom: its vehicle, its kind (head, brake, signal) and its side.
        lamps = [
            (geom_id[lamp_geom(name, lamp)], v, lamp)
            for v, name in enumerate(fleet.names)
            for lamp in LAMPS
            if lamp_geom(name, lamp) in geom_id
        ]
        self.lamp_geom = np.array([g for g, _, _ in lamps], dtype=np.int64)
        self.lamp_vehicle = np.array([v for _, v, _ in lamps], dtype=np.int64)
        self.lamp_kind = np.array([lamp.split("_")[0] for _, _, lamp in lamps])
        self.lamp_left = np.array([lamp.endswith("left") for _, _, lamp in lamps], dtype=bool)
        self.spin = np.zeros((len(fleet.names), 4))
        self._time: float | None = None
        self._scene_index: dict[int, int] = {}
        self._scene_size = -1

    def _advance_spin(self) -> None:
        """Integrate the wheels' turns since the last call (a view's frame)."""
        t = self.fleet.time
        if self._time is not None and t > self._time:
            self.spin = np.mod(
                self.spin + self.fleet.state.wheel_speed * (t - self._time), 2 * math.pi
            )
        self._time = t

    def wheel_poses(
        self, parts: np.ndarray | None = None, data: mujoco.MjData | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """World positions (P, 3) and rotations (P, 3, 3) of the wheel parts ``parts`` (a
        mask or indices over :attr:`part_geom`; all of them by default) now, on the chassis
        poses of ``data`` (the drawn data; the fleet's by default)."""
        fleet = self.fleet
        d = fleet.data if data is None else data
        pick = slice(None) if parts is None else parts
        v, w = self.part_vehicle[pick], self.part_wheel[pick]
        chassis_pos = d.xpos[self.body_id][v]
        chassis_rot = d.xmat[self.body_id].reshape(-1, 3, 3)[v]
        stroke = np.clip(fleet.state.compression, 0.0, self.travel[:, None])
        centre = self.mounts[v, w].copy()
        centre[:, 2] += stroke[v, w]
        steer, spin = fleet.state.wheel_angle[v, w], self.spin[v, w]
        cs, ss, cr, sr = np.cos(steer), np.sin(steer), np.cos(spin), np.sin(spin)
        zero, one = np.zeros_like(steer), np.ones_like(steer)
        yaw = np.stack([cs, -ss, zero, ss, cs, zero, zero, zero, one], 1).reshape(-1, 3, 3)
        roll = np.stack([cr, zero, sr, zero, one, zero, -sr, zero, cr], 1).reshape(-1, 3, 3)
        turn = yaw @ roll
        local = centre + np.einsum("pij,pj->pi", turn, self.part_offset[pick])
        position = chassis_pos + np.einsum("pij,pj->pi", chassis_rot, local)
        rotation = chassis_rot @ turn @ self.part_rotation[pick]
        return position, rotation

    def lamp_states(self) -> np.ndarray:
        """Whether each lamp of :attr:`lamp_geom` is lit now (a mask)."""
        fleet = self.fleet
        v = self.lamp_vehicle
        blink_on = (fleet.time * BLINK_HZ) % 1.0 < 0.5
        braking = (fleet.brake > BRAKE_LIT_ABOVE) | (fleet.handbrake > 0.5)
        signal = np.where(self.lamp_left, fleet.signal_left[v], fleet.signal_right[v])
        kind = self.lamp_kind
        return (
            (kind == "head")
            | ((kind == "brake") & braking[v])
            | ((kind == "signal") & signal & blink_on)
        )

    def _index(self, scene: mujoco.MjvScene) -> dict[int, int]:
        """Scene slot of each model geom, rebuilt when the scene's geoms changed."""
        index = self._scene_index
        probe = next(iter(index.items()), None)
        if (
            probe is not None
            and self._scene_size == scene.ngeom
            and scene.geoms[probe[1]].objid == probe[0]
        ):
            return index
        geom = int(mujoco.mjtObj.mjOBJ_GEOM)
        index = {}
        for slot in range(scene.ngeom):
            s = scene.geoms[slot]
            if s.objtype == geom:
                index[s.objid] = slot
        self._scene_index, self._scene_size = index, scene.ngeom
        return index

    def dress(self, scene: mujoco.MjvScene, data: mujoco.MjData | None = None) -> None:
        """Move the wheel geoms of ``scene`` and light its lamps (after ``update_scene``
        with ``data``, the fleet's by default), for the vehicles near its camera
        (:data:`WHEEL_RANGE`, :data:`LAMP_RANGE`)."""
        self._advance_spin()
        index = self._index(scene)
        fleet = self.fleet
        d = fleet.data if data is None else data
        camera = np.asarray(scene.camera[0].pos, dtype=np.float64)
        distance = np.linalg.norm(d.xpos[self.body_id] - camera, axis=1)
        parts = np.flatnonzero(distance[self.part_vehicle] < WHEEL_RANGE)
        if len(parts):
            position, rotation = self.wheel_poses(parts, d)
            for k, g in enumerate(self.part_geom[parts]):
                slot = index.get(int(g))
                if slot is not None:
                    s = scene.geoms[slot]
                    s.pos[:] = position[k]
                    s.mat[:] = rotation[k]
        lit = self.lamp_states() & (distance[self.lamp_vehicle] < LAMP_RANGE)
        for k in np.flatnonzero(lit):
            slot = index.get(int(self.lamp_geom[k]))
            if slot is not None:
                rgba, emission = LIT[str(self.lamp_kind[k])]
                s = scene.geoms[slot]
                s.rgba[:] = rgba
                s.emission = emission
