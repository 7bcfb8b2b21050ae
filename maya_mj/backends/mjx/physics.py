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
"""

from __future__ import annotations

import contextlib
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
from maya_mj.vehicle.params import VehicleParams

# MJX prints to stdout that MuJoCo Warp is missing; this backend is the JAX one, which
# needs no Warp, and the commands' stdout is theirs (tables, JSON).
with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx


class BodyModel(NamedTuple):
    """The single-body MJX model and the per-vehicle fields mapped over it."""

    model: Any  # mjx.Model of one free body
    in_axes: Any  # the model's in_axes: body_mass and body_inertia batched
    timestep: float
    mass_matrix: str  # the layout MJX factors: a key of MASS_MATRIX_LAYOUTS


MASS_MATRIX_LAYOUTS = {
    "dense": mujoco.mjtJacobian.mjJAC_DENSE,
    "sparse": mujoco.mjtJacobian.mjJAC_SPARSE,
}


# The layout measured best on every JAX backend. A dense matrix is factored and solved by
# library calls, each of which breaks XLA's fusion: on a GPU cuSOLVER and cuBLAS took 30 %
# of the kernel time at 16k worlds, and the sparse layout, plain JAX, runs 1.46x faster there
# (docs/BENCHMARKS.md); on CPU jaxlib's batched LAPACK Cholesky hung at 3,000 vehicles on
# two cores. Both layouts give the same motion.
DEFAULT_MASS_MATRIX = "sparse"


def body_model(
    params: list[VehicleParams], timestep: float, integrator: int, mass_matrix: str | None = None
) -> BodyModel:
    """One free body, with ``len(params)`` sets of mass and inertia (one per vehicle).
    ``mass_matrix``: "dense" or "sparse" (:data:`MASS_MATRIX_LAYOUTS`); None takes
    :data:`DEFAULT_MASS_MATRIX`. Both give the same motion to rounding."""
    layout = mass_matrix or DEFAULT_MASS_MATRIX
    if layout not in MASS_MATRIX_LAYOUTS:
        raise ValueError(f"mass_matrix={layout!r}: have {sorted(MASS_MATRIX_LAYOUTS)}")
    spec = mujoco.MjSpec()
    spec.option.timestep = timestep
    spec.option.integrator = integrator
    spec.option.jacobian = MASS_MATRIX_LAYOUTS[layout]
    body = spec.worldbody.add_body(name="chassis")
    body.add_freejoint(name="free")
    body.explicitinertial = True
    body.mass = params[0].chassis.mass
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = list(params[0].chassis.inertia)
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], contype=0, conaffinity=0)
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
    """``n`` bodies' mjx.Data, at rest at the origin."""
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


def kinematics(data: Any) -> Kinematics:
    """Chassis pose and world-frame velocities from ``qpos``/``qvel`` of a free body (what
    ``mj_step1`` gives the CPU kernels: the body's frame origin is its centre of mass)."""
    q = data.qpos[:, 3:7]
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    rotation = jnp.stack(
        [
            jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )
    # A free joint's angular velocity is in the body frame.
    angular = jnp.einsum("nij,nj->ni", rotation, data.qvel[:, 3:6])
    return Kinematics(data.qpos[:, 0:3], rotation, data.qvel[:, 0:3], angular)


def make_substep(body: BodyModel, road: RoadSurfaces, cond: Conditions, curves: np.ndarray):
    """``substep(data, state, controls, params) -> (data, state, telemetry)``: one physics
    step of ``n`` vehicles (flat over worlds), pure and jit-able; ``curves`` is the tyre
    curve table (:func:`maya_mj.vehicle.fleet.pack_tyre_curves`)."""
    vehicle_step = make_batched_vehicle_step(curves)
    step = jax.vmap(mjx.step, in_axes=(body.in_axes, 0))
    dt = body.timestep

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
    overlaps another active one's, by the separating-axis test on the four edge normals."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    axes = jnp.stack([jnp.stack([c, s], -1), jnp.stack([-s, c], -1)], axis=1)  # (V,2,2)
    centre = jnp.stack([x, y], -1)
    half = jnp.stack([0.5 * length, 0.5 * width], -1)  # (V,2)
    delta = centre[None, :, :] - centre[:, None, :]  # (V,V,2) from i to j

    def separated_on(u):  # u (V,V,2,2): two candidate axes for each pair
        distance = jnp.abs(jnp.einsum("ijk,ijak->ija", delta, u))
        reach_i = jnp.abs(jnp.einsum("iak,ijbk->ijab", axes, u))
        reach_j = jnp.abs(jnp.einsum("jak,ijbk->ijab", axes, u))
        radius = jnp.einsum("ia,ijab->ijb", half, reach_i) + jnp.einsum(
            "ja,ijab->ijb", half, reach_j
        )
        return jnp.any(distance > radius, axis=-1)

    n = x.shape[0]
    own = jnp.broadcast_to(axes[:, None], (n, n, 2, 2))
    other = jnp.broadcast_to(axes[None, :], (n, n, 2, 2))
    apart = separated_on(own) | separated_on(other)
    pair = active[:, None] & active[None, :] & ~jnp.eye(x.shape[0], dtype=bool)
    return jnp.any(pair & ~apart, axis=1)
