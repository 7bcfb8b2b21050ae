"""The multibody vehicles (:mod:`maya_mj.vehicle.multibody`) behind the fleet's driving
interface, so that the test track's runs drive either vehicle model unchanged.

The slip model (:class:`maya_mj.vehicle.fleet.Fleet`) computes tyre, suspension and
powertrain forces in our kernels; here MuJoCo's own joints, contacts and actuators do
everything, and this class only maps the normalised controls onto the actuators and reads
the vehicle back in the shape of :class:`~maya_mj.vehicle.fleet.VehicleReadout`. It drives
what the test track needs (``vehicle.model=mjcf`` on ``testdrive``), not the traffic: the
traffic's planner reads the slip model's drive state.

What the multibody vehicle has not: a gearbox (its motor gives first gear's wheel torque at
the torque curve's peak, so ``gear`` reads 1 and ``engine_rpm`` follows the wheels in first
gear), ABS and traction control (``skid`` reads whether a wheel slips past the driving
conditions' limits), a brake that holds at rest (its damper weakens with the speed), and the
driving conditions' grip scale (its contact friction is the tyre's peak).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from maya_mj.vehicle.fleet import UNSTABLE_WARNINGS, DrivenVehicles, PhysicsDiverged, VehicleReadout
from maya_mj.vehicle.mjcf import WHEEL_NAMES
from maya_mj.vehicle.params import DrivingConditions, VehicleParams

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
# The tyres' contacts chatter: a wheel loaded with 2 kN on average reads zero for a step now
# and then. The readout's normal force is the contact force through a first-order filter of
# this time constant, as a load cell of some bandwidth would read it, so that a lift means a
# wheel off the road and not one step between two contacts.
LOAD_FILTER_S = 0.025


class MultibodyFleet(DrivenVehicles):
    """Multibody vehicles in one compiled model, driven with the slip model's controls.

    ``vehicles`` pairs each vehicle's name in ``model`` with its parameters (each built by
    :func:`maya_mj.vehicle.multibody.add_drivable_vehicle`).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        vehicles: Sequence[tuple[str, VehicleParams]],
        conditions: DrivingConditions | None = None,
    ) -> None:
        self.model, self.data = model, mujoco.MjData(model)
        self._init_vehicles(vehicles, conditions)
        self.timestep = float(model.opt.timestep)

        def find(kind: mujoco.mjtObj, name: str) -> int:
            i = mujoco.mj_name2id(model, kind, name)
            if i < 0:
                raise KeyError(
                    f"vehicle model has no {name!r}: build it with "
                    "maya_mj.vehicle.multibody.add_drivable_vehicle"
                )
            return i

        joint, actuator, geom = (
            mujoco.mjtObj.mjOBJ_JOINT,
            mujoco.mjtObj.mjOBJ_ACTUATOR,
            mujoco.mjtObj.mjOBJ_GEOM,
        )
        self.body_id = np.array([find(mujoco.mjtObj.mjOBJ_BODY, n) for n in self.names])
        free = [find(joint, f"{n}/free") for n in self.names]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in free])
        self.dof_adr = np.array([model.jnt_dofadr[j] for j in free])
        self.spin_dof = np.array(
            [
                [model.jnt_dofadr[find(joint, f"{n}/spin_{w}")] for w in WHEEL_NAMES]
                for n in self.names
            ]
        )
        self.steer_qpos = np.array(
            [
                [model.jnt_qposadr[find(joint, f"{n}/steer_{w}")] for w in ("fl", "fr")]
                for n in self.names
            ]
        )
        self.tyre_geom = np.array(
            [[find(geom, f"{n}/tyre_{w}") for w in WHEEL_NAMES] for n in self.names]
        )
        self._tyre_slot = {
            int(g): (v, w) for v, row in enumerate(self.tyre_geom) for w, g in enumerate(row)
        }
        self.actuators = {
            key: np.array([find(actuator, f"{n}/{key}") for n in self.names])
            for key in ("throttle", "steering", "brake")
        }
        n = len(self.names)
        self.steer = np.zeros(n)  # rad at the road wheels, rate-limited as the slip model's
        self._steer_rate = np.array([p.steering.max_rate for p in self.params])
        self._steer_lock = np.array([p.steering.max_angle for p in self.params])
        self.load = np.zeros((n, 4))  # N on each tyre, filtered (LOAD_FILTER_S)
        mujoco.mj_forward(model, self.data)
        self.load = self._normal_forces()

    # -- the Fleet's driving interface ----------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    def step(self, substeps: int = 1) -> None:
        """Advance ``substeps`` physics steps: the steering turns towards its command at the
        steering's rate, the pedals go to the actuators, MuJoCo steps."""
        d, dt = self.data, self.timestep
        rate, lock = self._steer_rate, self._steer_lock
        for _ in range(max(substeps, 0)):
            self.steer += np.clip(self.steering * lock - self.steer, -rate * dt, rate * dt)
            d.ctrl[self.actuators["steering"]] = self.steer
            d.ctrl[self.actuators["throttle"]] = self.throttle
            # The hand brake acts through the same dampers: the model has no rear-only lever.
            d.ctrl[self.actuators["brake"]] = np.maximum(self.brake, self.handbrake)
            start = d.time
            for w in UNSTABLE_WARNINGS:
                d.warning[w].number = 0
            mujoco.mj_step(self.model, d)
            if any(d.warning[w].number for w in UNSTABLE_WARNINGS):
                # MuJoCo has reset the data to the initial pose: every figure after it would
                # be of a vehicle teleported back to its start.
                raise PhysicsDiverged(
                    f"the multibody vehicles went unstable at t={start:.3f} s (MuJoCo reset "
                    "them after a NaN, infinite or huge state): their contacts do not hold "
                    "this manoeuvre"
                )
            blend = dt / (LOAD_FILTER_S + dt)
            self.load += blend * (self._normal_forces() - self.load)

    def place(self, vehicle: int | str, x: float, y: float, yaw: float, speed: float = 0.0) -> None:
        """Put the vehicle at ``(x, y)`` heading ``yaw``, rolling at ``speed`` along it (the
        wheels spinning to match), on its suspension as it stands: the height and the
        strokes are kept, so a vehicle settled on the track stays settled."""
        i = self.index(vehicle)
        m, d, q, a = self.model, self.data, self.qpos_adr[i], self.dof_adr[i]
        for j in np.flatnonzero(m.body_rootid[m.jnt_bodyid] == self.body_id[i]):
            free = m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
            dof = m.jnt_dofadr[j]
            d.qvel[dof : dof + (6 if free else 1)] = 0.0
        d.qpos[q : q + 2] = (x, y)
        d.qpos[q + 3 : q + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        d.qpos[self.steer_qpos[i]] = 0.0
        d.qvel[a : a + 3] = (speed * math.cos(yaw), speed * math.sin(yaw), 0.0)
        d.qvel[self.spin_dof[i]] = speed / self.params[i].wheels.radius
        self.steer[i] = 0.0
        mujoco.mj_forward(m, d)
        self.load[i] = self._normal_forces()[i]

    def _normal_forces(self) -> np.ndarray:
        """The road's normal force (N) on each tyre now, (V, 4)."""
        m, d = self.model, self.data
        normal = np.zeros((len(self.names), 4))
        force = np.zeros(6)
        for c in range(d.ncon):
            contact = d.contact[c]
            slot = self._tyre_slot.get(int(contact.geom1), self._tyre_slot.get(int(contact.geom2)))
            if slot is not None:
                mujoco.mj_contactForce(m, d, c, force)
                normal[slot] += force[0]
        return normal

    def readout(self, vehicle: int | str) -> VehicleReadout:
        i = self.index(vehicle)
        d, b, a = self.data, self.body_id[i], self.dof_adr[i]
        p = self.params[i]
        xmat = d.xmat[b].reshape(3, 3)
        velocity = d.qvel[a : a + 3]
        speed = float(velocity @ xmat[:, 0])
        spin = d.qvel[self.spin_dof[i]]
        steer = d.qpos[self.steer_qpos[i]]
        normal = self.load[i]
        # The kinematic slips, as the slip model's telemetry has them; sideways, the body's
        # side slip stands for each wheel's (the readout of a plot, not of a tyre model).
        reference = max(abs(speed), 1.0)
        forward_slip = (spin * p.wheels.radius - speed) / reference
        lateral = float(velocity @ xmat[:, 1])
        sideways = np.full(4, lateral / reference)
        pt = p.powertrain
        rpm = abs(float(np.mean(spin))) * pt.gear_ratios[0] * pt.final_drive * RPM_PER_RAD_S
        cond = self.conditions
        return VehicleReadout(
            name=self.names[i],
            position=tuple(float(v) for v in d.xpos[b]),
            yaw=math.atan2(xmat[1, 0], xmat[0, 0]),
            velocity=tuple(float(v) for v in velocity),
            speed=speed,
            acceleration=tuple(float(v) for v in d.qacc[a : a + 3]),
            yaw_rate=float((xmat @ d.qvel[a + 3 : a + 6])[2]),
            roll=math.atan2(xmat[2, 1], xmat[2, 2]),
            steer_angle=float(np.mean(steer)),
            tire_angle=(float(steer[0]), float(steer[1]), 0.0, 0.0),
            wheel_speed=tuple(float(s) for s in spin),
            forward_slip=tuple(float(s) for s in forward_slip),
            sideways_slip=tuple(float(s) for s in sideways),
            normal_force=tuple(float(n) for n in normal),
            engine_rpm=max(rpm, pt.idle_rpm),
            gear=1,
            skid=bool(
                np.any(np.abs(forward_slip) > cond.forward_slip_limit)
                or abs(lateral) / reference > cond.sideway_slip_limit
            ),  # fmt: skip
            throttle=float(self.throttle[i]),
            brake=float(self.brake[i]),
            handbrake=float(self.handbrake[i]),
            steering=float(self.steering[i]),
            signal_left=bool(self.signal_left[i]),
            signal_right=bool(self.signal_right[i]),
        )
