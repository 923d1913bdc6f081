"""MuJoCo MJX physics: the reference backend, with real contact against the floor plane."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from mujoco import mjx

from quadnav_jax.physics.aerodynamics import aero_params, drag_force
from quadnav_jax.physics.base import Kinematics, VehicleParams
from quadnav_jax.physics.model import load_mj_model, quadrotor_spec


class MjxPhysics:
    """Wraps `mjx.step`; the MJCF is parsed and put on the device once, at construction."""

    def __init__(self, model_path: str | None = None, body_drag: bool = False):
        self.mj_model = load_mj_model(model_path)
        self.spec = quadrotor_spec(model_path)
        # Drag enters as an external force at the centre of mass (xfrc_applied, world frame),
        # computed from the state before the step: the same force the rigid backend adds.
        self.aero = aero_params(model_path) if body_drag else None
        self.mjx_model = mjx.put_model(self.mj_model)
        # mjx.step as a jitted function of the state and the mass scale (the model a constant of
        # it): the signature check below traces it once, and every env program that calls
        # `step` then reuses that trace (MJX's Python takes about a second to trace).
        self._mjx_step = jax.jit(self._step_with_mass_scale)
        # A state made by init_state and a state returned by step must trace to the same jitted
        # signature (no retrace): every leaf of the template needs the dtype and weak type that
        # mjx.step gives it. make_data's leaves normally already have them; checking that costs a
        # trace (eval_shape), whereas compiling and running a step (the fallback) costs seconds.
        data = mjx.make_data(self.mjx_model)
        mass_scale = jax.ShapeDtypeStruct((), jnp.float32)
        stepped = jax.eval_shape(self._mjx_step, data, mass_scale)

        def signature(tree):
            return [
                (x.shape, x.dtype, getattr(getattr(x, "aval", x), "weak_type", False))
                for x in jax.tree_util.tree_leaves(tree)
            ]

        same = jax.tree_util.tree_structure(data) == jax.tree_util.tree_structure(
            stepped
        ) and signature(data) == signature(stepped)
        self._template = data if same else self._mjx_step(data, jnp.ones((), jnp.float32))

    def init_state(
        self, position: jnp.ndarray, quat: jnp.ndarray, angular_velocity: jnp.ndarray
    ) -> mjx.Data:
        """An MJX state at `position`, attitude `quat`, body rates `angular_velocity`, no speed."""
        template = jax.tree_util.tree_map(jnp.zeros_like, self._template)
        qpos = jnp.concatenate([position, quat]).astype(template.qpos.dtype)
        qvel = jnp.concatenate([jnp.zeros(3), angular_velocity]).astype(template.qvel.dtype)
        return template.replace(qpos=qpos, qvel=qvel)

    def _step_with_mass_scale(self, state: mjx.Data, mass_scale: jnp.ndarray) -> mjx.Data:
        """`mjx.step` of the model with the body's mass and inertia scaled by `mass_scale`."""
        body = self.spec.body_id
        model = self.mjx_model
        model = model.replace(
            body_mass=model.body_mass.at[body].multiply(mass_scale),
            body_inertia=model.body_inertia.at[body].multiply(mass_scale),
        )
        return mjx.step(model, state)

    def step(self, state: mjx.Data, motor_thrusts: jnp.ndarray, vehicle: VehicleParams) -> mjx.Data:
        """One `mjx.step` with the rotor thrusts as actuator controls (and drag, if modelled)."""
        state = state.replace(ctrl=motor_thrusts)
        if self.aero is not None:
            force = jnp.stack(drag_force(self.aero, state.qvel[0:3], state.qpos[3:7]))
            wrench = jnp.concatenate([force, jnp.zeros(3)]).astype(state.xfrc_applied.dtype)
            state = state.replace(xfrc_applied=state.xfrc_applied.at[self.spec.body_id].set(wrench))
        return self._mjx_step(state, jnp.asarray(vehicle.mass_scale, jnp.float32))

    def kinematics(self, state: mjx.Data) -> Kinematics:
        """Free-joint qpos/qvel: MuJoCo gives linear velocity in world and angular in body frame."""
        return Kinematics(
            position=state.qpos[0:3],
            quat=state.qpos[3:7],
            velocity=state.qvel[0:3],
            angular_velocity=state.qvel[3:6],
        )
