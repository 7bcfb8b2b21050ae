"""The vehicles' physics on MJX: the CPU backend's force kernels and ``mjx.step``, batched.

A vehicle is one free rigid body (``maya_mj.vehicle.mjcf``), and the wheels, suspension,
tires and powertrain are forces that :mod:`maya_mj.vehicle.dynamics` computes from its
pose: the same element kernels the CPU backend compiles with numba, here on ``jax.numpy``
under ``vmap``. Vehicles touch each other only through contacts, which traffic avoids by
construction, so each vehicle's rigid body is stepped on its own: one MJX model of a
single free body, ``vmap``-ed over every vehicle of every world, with its mass and
inertia as batched model fields (``in_axes``, as MuJoCo Playground randomises models).
That keeps each ``mjx.step`` at six degrees of freedom instead of a 6V-dof world whose mass
matrix MJX would factor densely. Contacts are therefore off: collisions are detected
between the vehicles' footprints (:func:`footprint_overlaps`) and counted, not resolved.

The step order is the CPU backend's (``mj_step1``, kernels, ``mj_step2``): the kernels read
the pose of the current ``qpos``, their wrench goes into ``xfrc_applied``, and ``mjx.step``
integrates with the same time step and integrator.

**The diagonal layout** (the default, :func:`free_body_step`) does without ``mjx.step``. A
free body whose frame sits at its centre of mass on its principal axes has, in MuJoCo's
coordinates (world-frame translation, body-frame rotation), the constant diagonal mass
matrix ``diag(m, m, m, Ixx, Iyy, Izz)``: there is nothing to factor. Its step is Newton's and
Euler's equations and MuJoCo's Euler integrator in closed form, on a state of 19 numbers
(:class:`Chassis`: ``qpos``, ``qvel``, ``qacc``) in place of MJX's ``Data`` (hundreds, with
the kinematic tree's intermediates), which is what a batched rollout moves through memory
every substep. It agrees with ``mjx.step`` to rounding (``tests/test_mjx.py``); the
"dense" and "sparse" layouts keep ``mjx.step`` for comparison.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from maya_mj.vehicle.dynamics import (
    Conditions,
    Controls,
    DriveState,
    Kinematics,
    RoadSurfaces,
    VehicleArrays,
    make_batched_vehicle_step,
)
from maya_mj.vehicle.mjcf import free_body_spec
from maya_mj.vehicle.params import VehicleParams

# MJX prints to stdout that MuJoCo Warp is missing; this backend is the JAX one, which
# needs no Warp, and the commands' stdout is theirs (tables, JSON).
with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx


class BodyModel(NamedTuple):
    """The single-body MJX model and the per-vehicle fields mapped over it."""

    model: Any  # mjx.Model of one free body (the diagonal layout: a RigidBody)
    in_axes: Any  # the model's in_axes: body_mass and body_inertia batched
    timestep: float
    mass_matrix: str  # the layout: a key of MASS_MATRIX_LAYOUTS, or "diagonal"
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)


class RigidBody(NamedTuple):
    """What the diagonal layout needs of each vehicle's chassis: (n,) mass, (n, 3) principal
    moments of inertia about the centre of mass."""

    body_mass: Any
    body_inertia: Any


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Chassis:
    """The free bodies' state in MuJoCo's coordinates: ``qpos`` (n, 7) position and
    quaternion (w, x, y, z), ``qvel`` (n, 6) world-frame linear and body-frame angular
    velocity, ``qacc`` (n, 6) the last step's acceleration. The fields MJX's ``Data`` has
    under these names, so that placing and reading a vehicle is one code for both."""

    qpos: Any
    qvel: Any
    qacc: Any

    def replace(self, **fields) -> Chassis:
        return dataclasses.replace(self, **fields)


MASS_MATRIX_LAYOUTS = {
    "dense": mujoco.mjtJacobian.mjJAC_DENSE,
    "sparse": mujoco.mjtJacobian.mjJAC_SPARSE,
}
LAYOUTS = ("diagonal", *MASS_MATRIX_LAYOUTS)


# The closed form: no factorisation, no library calls to break XLA's fusion, and a state of
# 19 numbers a vehicle: 2.8x the sparse mjx.step on an H100 at 16k worlds (215 M
# vehicle-steps/s, 49 kernels a substep against 608; docs/BENCHMARKS.md). Of mjx.step's
# layouts the sparse one ran best (on a GPU cuSOLVER and cuBLAS took 30 % of the dense
# layout's kernel time at 16k worlds; on CPU jaxlib's batched LAPACK Cholesky hung at 3,000
# vehicles on two cores). All give the same motion.
DEFAULT_MASS_MATRIX = "diagonal"


def body_model(
    params: list[VehicleParams], timestep: float, integrator: int, mass_matrix: str | None = None
) -> BodyModel:
    """One free body, with ``len(params)`` sets of mass and inertia (one per vehicle).
    ``mass_matrix``: "diagonal" (:func:`free_body_step`), "dense" or "sparse" (``mjx.step``,
    :data:`MASS_MATRIX_LAYOUTS`); None takes :data:`DEFAULT_MASS_MATRIX`. All give the same
    motion to rounding."""
    layout = mass_matrix or DEFAULT_MASS_MATRIX
    if layout not in LAYOUTS:
        raise ValueError(f"mass_matrix={layout!r}: have {sorted(LAYOUTS)}")
    if layout == "diagonal":
        if integrator != mujoco.mjtIntegrator.mjINT_EULER:
            raise ValueError(
                f"integrator={integrator}: the diagonal layout integrates as MuJoCo's Euler "
                "does; use mass_matrix=sparse for another integrator"
            )
        body = RigidBody(
            jnp.asarray([p.chassis.mass for p in params]),
            jnp.asarray([list(p.chassis.inertia) for p in params]),
        )
        return BodyModel(body, RigidBody(0, 0), timestep, layout)
    spec = free_body_spec(
        params[0].chassis.mass, params[0].chassis.inertia, timestep, integrator,
        MASS_MATRIX_LAYOUTS[layout],
    )  # fmt: skip
    compiled = spec.compile()
    model = mjx.put_model(compiled)
    mass = np.array([[0.0, p.chassis.mass] for p in params])
    inertia = np.array([[[0.0, 0.0, 0.0], list(p.chassis.inertia)] for p in params])
    model = model.tree_replace(
        {
            "body_mass": jnp.asarray(mass, model.body_mass.dtype),
            "body_inertia": jnp.asarray(inertia, model.body_inertia.dtype),
        }
    )
    axes = jax.tree.map(lambda _: None, model).tree_replace({"body_mass": 0, "body_inertia": 0})
    return BodyModel(model, axes, timestep, layout)


def initial_bodies(body: BodyModel, n: int) -> Any:
    """``n`` bodies' state (:class:`Chassis`, or mjx.Data for ``mjx.step``), at rest at the
    origin."""
    if body.mass_matrix == "diagonal":
        dtype = body.model.body_mass.dtype
        qpos = jnp.zeros((n, 7), dtype).at[:, 3].set(1.0)
        return Chassis(qpos, jnp.zeros((n, 6), dtype), jnp.zeros((n, 6), dtype))
    data = mjx.make_data(_one(body, 0))
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (n, *x.shape)).copy(), data)


def _one(body: BodyModel, i: int):
    return body.model.tree_replace(
        {"body_mass": body.model.body_mass[i], "body_inertia": body.model.body_inertia[i]}
    )


def place(data: Any, x, y, yaw, z, speed) -> Any:
    """Bodies at (x, y, z) heading ``yaw`` and rolling forward at ``speed`` (all (n,)), not
    accelerating (a readout before their first step must not show the last one's)."""
    zeros = jnp.zeros_like(x)
    qpos = jnp.stack([x, y, z, jnp.cos(yaw / 2), zeros, zeros, jnp.sin(yaw / 2)], axis=-1)
    qvel = jnp.stack(
        [speed * jnp.cos(yaw), speed * jnp.sin(yaw), zeros, zeros, zeros, zeros], axis=-1
    )
    return data.replace(qpos=qpos, qvel=qvel, qacc=jnp.zeros_like(qvel))


def quaternion_matrix(q) -> jnp.ndarray:
    """(n, 3, 3) rotation matrices of unit quaternions ``q`` (n, 4), (w, x, y, z)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return jnp.stack(
        [
            jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def kinematics(data: Any) -> Kinematics:
    """Chassis pose and world-frame velocities from ``qpos``/``qvel`` of a free body (what
    ``mj_step1`` gives the CPU kernels: the body's frame origin is its centre of mass)."""
    rotation = quaternion_matrix(data.qpos[:, 3:7])
    # A free joint's angular velocity is in the body frame.
    angular = jnp.einsum("nij,nj->ni", rotation, data.qvel[:, 3:6])
    return Kinematics(data.qpos[:, 0:3], rotation, data.qvel[:, 0:3], angular)


def _quaternion_product(a, b) -> jnp.ndarray:
    aw, ax, ay, az = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    bw, bx, by, bz = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return jnp.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def free_body_step(chassis: Chassis, wrench, body: RigidBody, dt: float, gravity) -> Chassis:
    """One step of MuJoCo's Euler integrator for free bodies pushed by ``wrench`` (n, 6): a
    world-frame force and torque at the centre of mass, as ``xfrc_applied`` holds them.

    With the body frame at the centre of mass on the principal axes, the equations of
    motion in MuJoCo's coordinates separate: ``m a = F + m g`` for the translation (world
    frame) and Euler's ``I dω/dt = Rᵀτ - ω × Iω`` for the rotation (body frame), with ``I``
    the constant diagonal of principal moments. The integrator is MuJoCo's (semi-implicit
    Euler with no damping): velocities first, then the position with the new velocity and
    the quaternion turned by the new body-frame angular velocity (``mju_quatIntegrate``)
    and normalised."""
    position, quaternion = chassis.qpos[:, :3], chassis.qpos[:, 3:7]
    velocity, omega = chassis.qvel[:, :3], chassis.qvel[:, 3:]
    rotation = quaternion_matrix(quaternion)
    mass, inertia = body.body_mass[:, None], body.body_inertia
    linear = wrench[:, :3] / mass + jnp.asarray(gravity, wrench.dtype)
    torque = jnp.einsum("nji,nj->ni", rotation, wrench[:, 3:])  # in the body frame
    angular = (torque - jnp.cross(omega, inertia * omega)) / inertia
    velocity = velocity + dt * linear
    omega = omega + dt * angular
    speed = jnp.linalg.norm(omega, axis=-1, keepdims=True)
    half = 0.5 * dt * speed
    # sin(half)/|ω| for the turn's axis, with its limit dt/2 at rest.
    scale = jnp.where(speed > 1e-15, jnp.sin(half) / jnp.where(speed > 1e-15, speed, 1.0), 0.5 * dt)
    turn = jnp.concatenate([jnp.cos(half), scale * omega], axis=-1)
    quaternion = _quaternion_product(quaternion, turn)
    quaternion = quaternion / jnp.linalg.norm(quaternion, axis=-1, keepdims=True)
    return Chassis(
        qpos=jnp.concatenate([position + dt * velocity, quaternion], axis=-1),
        qvel=jnp.concatenate([velocity, omega], axis=-1),
        qacc=jnp.concatenate([linear, angular], axis=-1),
    )


def make_substep(body: BodyModel, road: RoadSurfaces, cond: Conditions, curves: np.ndarray):
    """``substep(data, state, controls, params) -> (data, state, telemetry)``: one physics
    step of ``n`` vehicles (flat over worlds), pure and jit-able; ``curves`` is the tyre
    curve table (:func:`maya_mj.vehicle.fleet.pack_tyre_curves`)."""
    vehicle_step = make_batched_vehicle_step(curves)
    dt = body.timestep
    if body.mass_matrix == "diagonal":

        def substep(data, state: DriveState, controls: Controls, params: VehicleArrays, model):
            kin = kinematics(data)
            force, torque, state, telemetry = vehicle_step(
                kin, road, state, controls, params, cond, dt
            )
            wrench = jnp.concatenate([force, torque], axis=-1).astype(data.qvel.dtype)
            return free_body_step(data, wrench, model, dt, body.gravity), state, telemetry

        return substep
    step = jax.vmap(mjx.step, in_axes=(body.in_axes, 0))

    def substep(data, state: DriveState, controls: Controls, params: VehicleArrays, model):
        kin = kinematics(data)
        force, torque, state, telemetry = vehicle_step(kin, road, state, controls, params, cond, dt)
        wrench = jnp.concatenate([force, torque], axis=-1).astype(data.xfrc_applied.dtype)
        data = data.replace(xfrc_applied=data.xfrc_applied.at[:, 1].set(wrench))
        return step(model, data), state, telemetry

    return substep


def scene_road(hd_map, params: VehicleParams, timestep: float) -> RoadSurfaces:
    """The road surfaces of ``hd_map``'s scene, as the CPU backend's wheel rays see them."""
    from maya_mj.vehicle.fleet import road_surfaces
    from maya_mj.world.scene import build_scene

    model = build_scene(hd_map, [("probe", params)], timestep).model
    return road_surfaces(model, mujoco.MjData(model))


def pose_compression(kernels, kin: Kinematics, road: RoadSurfaces, p: VehicleArrays):
    """(n, 4) suspension compression in the pose ``kin``, clamped to the travel (the CPU
    backend's ``Fleet.place``)."""

    def wheel(v, w):
        rot, pos = kin.rotation[v], kin.position[v]
        mount = jnp.stack([p.mount_x[v, w], p.mount_y[v, w], p.mount_z[v]])
        origin = pos + rot @ mount
        distance, _, _, _ = kernels.cast_ray(
            origin[0], origin[1], origin[2], -rot[0, 2], -rot[1, 2], -rot[2, 2], road
        )
        return jnp.clip(kernels.suspension_compression(distance, p, v), 0.0, p.travel[v])

    n = kin.position.shape[0]
    return jax.vmap(lambda v: jax.vmap(lambda w: wheel(v, w))(jnp.arange(4)))(jnp.arange(n))


def footprint_overlaps(x, y, yaw, length, width, active) -> jnp.ndarray:
    """(V,) bool per world: whether each vehicle's footprint (an oriented rectangle)
    overlaps another active one's, by the separating-axis test on the four edge normals.

    Written out per pair in scalars: as ``einsum``s over the (V, V) pairs, XLA made the
    test a batched matrix product, 13 % of an RL step's kernel time on an H200. On the axes
    of footprint ``i`` its own reach is its half length or width; the other's comes from the
    pair's relative heading (``cos`` and ``sin`` of yaw_j - yaw_i), and alike for ``j``'s."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    half_l, half_w = 0.5 * length, 0.5 * width
    dx, dy = x[None, :] - x[:, None], y[None, :] - y[:, None]  # (V, V) from i to j
    ci, si, cj, sj = c[:, None], s[:, None], c[None, :], s[None, :]
    li, wi, lj, wj = half_l[:, None], half_w[:, None], half_l[None, :], half_w[None, :]
    cos_rel = jnp.abs(ci * cj + si * sj)
    sin_rel = jnp.abs(ci * sj - si * cj)
    apart = (
        (jnp.abs(dx * ci + dy * si) > li + lj * cos_rel + wj * sin_rel)  # i's length axis
        | (jnp.abs(dy * ci - dx * si) > wi + lj * sin_rel + wj * cos_rel)  # i's width axis
        | (jnp.abs(dx * cj + dy * sj) > lj + li * cos_rel + wi * sin_rel)  # j's length axis
        | (jnp.abs(dy * cj - dx * sj) > wj + li * sin_rel + wi * cos_rel)  # j's width axis
    )
    pair = active[:, None] & active[None, :] & ~jnp.eye(x.shape[0], dtype=bool)
    return jnp.any(pair & ~apart, axis=1)
