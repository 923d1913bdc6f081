"""QuadNavEnv: the paper's battery-constrained navigation task as a pure env (brax's API).

One `step` is one control step (0.25 s by default): the action (eq. 2, tanh-scaled to the per-axis
velocity limit) is held while the cascaded velocity controller and the physics run their
substeps; then the battery (eq. 3), the reward (eq. 4) and the terminations are computed once.

Everything that must re-randomise per episode (goal, battery, vehicle noise, the key of the next
reset) lives in `State.pipeline_state`, a `QuadState`, never in `State.info`: brax's
AutoResetWrapper never resets `info`. `quadnav_jax.envs.AutoResetWrapper` re-draws a fresh
episode from that key on every reset.

Where each per-step output lives (`State.metrics` or `State.info`): envs/step_outputs.py.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from quadnav_jax.config import EnvConfig
from quadnav_jax.control.velocity_controller import VelocityController
from quadnav_jax.envs.base import Env, State
from quadnav_jax.envs.battery import battery_drain
from quadnav_jax.envs.energy import RotorPowerBattery
from quadnav_jax.envs.episode_reward import outside_arena, relabelled_reward, step_reward_terms
from quadnav_jax.envs.observation import make_observation, with_goal
from quadnav_jax.envs.step_outputs import STEP_METRICS
from quadnav_jax.envs.substeps import SubstepFlight, fly_substeps
from quadnav_jax.envs.terminations import (
    BATTERY_EMPTY,
    CRASH,
    INVALID_ACTION,
    OUT_OF_BOUNDS,
    RUNNING,
    SUCCESS,
    TIME_LIMIT,
    UNSTABLE,
    is_crash,
)
from quadnav_jax.physics import make_physics, quadrotor_spec
from quadnav_jax.physics.aerodynamics import aero_params
from quadnav_jax.physics.base import VehicleParams
from quadnav_jax.physics.model import check_env_model
from quadnav_jax.physics.rotations import euler_to_quat

# A foot below rest height + this margin counts as touching the ground.
GROUND_CONTACT_MARGIN = 0.03


@struct.dataclass
class QuadState:
    """The whole per-episode state: physics, battery, goal, vehicle noise and bookkeeping."""

    physics: object  # the backend's state (mjx.Data or the rigid backend's state)
    controller_integral: jnp.ndarray  # [3] velocity-error integrator of the low-level loop
    battery: jnp.ndarray  # remaining battery
    battery_used: jnp.ndarray  # sum of eq. 3 drains so far (measured even when not observed)
    goal: jnp.ndarray  # [3]
    vehicle: VehicleParams  # per-episode model noise
    distance: jnp.ndarray  # distance to goal after the last step (for eq. 4's progress term)
    taken_off: jnp.ndarray  # bool: has risen above arena_z_min once
    steps: jnp.ndarray  # control steps taken in this episode
    rng: jnp.ndarray  # key of the next reset


class QuadNavEnv(Env):
    """Quadcopter goal navigation with a battery (docs/task.md); brax `Env` API, pure, jittable."""

    def __init__(self, config: EnvConfig | None = None):
        self.config = config = config or EnvConfig()
        # Check the period against the MJCF (parsed once, cached) before the backend is built:
        # building MJX compiles a step, seconds spent before a config error would surface.
        check_env_model(config)  # a readable MJCF, and a whole number of its timesteps
        timestep = quadrotor_spec(config.model_path).timestep
        self.substeps = int(round(config.control_period / timestep))
        self.physics = make_physics(config.physics, config.model_path, body_drag=config.body_drag)
        self.spec = self.physics.spec
        # energy_model=rotor_power: the battery integrates rotor power over the substeps
        # (docs/energy.md); None keeps eq. 3, computed once per control step.
        self.energy = (
            RotorPowerBattery(
                aero_params(config.model_path),
                config.energy,
                timestep,
                config.battery_capacity,
            )
            if config.energy_model == "rotor_power"
            else None
        )
        self._initial_battery = (
            config.battery_capacity if self.energy is None else self.energy.initial_battery()
        )
        self.controller = VelocityController(self.spec, config.controller)
        # The substeps of one env (controller + physics) as a jitted function of its own: JAX
        # traces it once per env object and shape, and every program that steps this env (the
        # training block, the periodic evaluation, the final comparison) reuses that trace under
        # its vmap instead of tracing MJX's Python again. XLA inlines the call (training stays
        # bit-identical).
        self._fly_substeps = jax.jit(self._substeps_of_one_env)
        self.velocity_limit = jnp.asarray(config.velocity_limit)
        self._goals = jnp.asarray(config.goals)
        self._start_height = self.spec.rest_height
        # brax's DomainRandomizationVmapWrapper swaps `sys` per env (randomization_fn): it is the
        # nominal vehicle that each episode's own mass and thrust noise then multiplies.
        self.sys = VehicleParams.nominal()

    # --- brax Env API -------------------------------------------------------------------------
    @property
    def observation_size(self) -> int:
        """7 (eq. 1) or 6 without the battery; 3 more under observation=relative."""
        return self.config.observation_size

    @property
    def action_size(self) -> int:
        """Commanded [Vx, Vy, Vz] (eq. 2)."""
        return 3

    @property
    def dt(self) -> float:
        """Seconds per `step`: the control period."""
        return self.config.control_period

    @property
    def backend(self) -> str:
        """Name of the physics backend."""
        return self.config.physics

    def observation_scale(self) -> jnp.ndarray:
        """A fixed per-feature scale (arena size, capacity) learners may divide observations by."""
        return jnp.asarray(self.config.observation_scale())

    def sample_goal(self, key: jax.Array) -> jnp.ndarray:
        """One goal per episode: uniform over the goal set, or uniform in the goal region."""
        cfg = self.config
        if cfg.goal_sampling == "fixed":
            return self._goals[jax.random.randint(key, (), 0, self._goals.shape[0])]
        low, high = jnp.asarray(cfg.goal_region_low), jnp.asarray(cfg.goal_region_high)
        return jax.random.uniform(key, (3,), minval=low, maxval=high)

    def reset(self, rng: jax.Array) -> State:
        """A fresh episode: vehicle on the ground near `start`, slightly tilted, random goal."""
        cfg = self.config
        keys = jax.random.split(rng, 8)
        goal = self.sample_goal(keys[0])
        xy = jnp.asarray(cfg.start[:2]) + cfg.init_position_noise * jax.random.normal(keys[1], (2,))
        roll_pitch = cfg.init_tilt_noise * jax.random.normal(keys[2], (2,))
        yaw = cfg.init_yaw_noise * jax.random.normal(keys[3], ())
        quat = euler_to_quat(roll_pitch[0], roll_pitch[1], yaw)
        # Lift a tilted vehicle so that no foot starts inside the floor; it settles on take-off.
        lift = 0.2 * jnp.sin(jnp.max(jnp.abs(roll_pitch)))
        position = jnp.concatenate([xy, jnp.array([self._start_height]) + lift])
        omega = cfg.init_angular_velocity_noise * jax.random.normal(keys[4], (3,))
        vehicle = VehicleParams(
            mass_scale=self.sys.mass_scale
            * jax.random.uniform(keys[5], (), minval=1 - cfg.mass_noise, maxval=1 + cfg.mass_noise),
            thrust_scale=self.sys.thrust_scale
            * jax.random.uniform(
                keys[6], (), minval=1 - cfg.thrust_noise, maxval=1 + cfg.thrust_noise
            ),
        )
        physics = self.physics.init_state(position, quat, omega)
        distance = jnp.linalg.norm(goal - position)
        quad = QuadState(
            physics=physics,
            controller_integral=self.controller.init_state(),
            battery=jnp.asarray(self._initial_battery, jnp.float32),
            battery_used=jnp.zeros((), jnp.float32),
            goal=goal,
            vehicle=vehicle,
            distance=distance,
            taken_off=jnp.zeros((), bool),
            steps=jnp.zeros((), jnp.int32),
            rng=keys[7],
        )
        zero = jnp.zeros(())
        metrics = {name: jnp.zeros((), jnp.float32) for name in STEP_METRICS}
        info = self._step_info(
            quad,
            jnp.zeros((), jnp.int32),
            jnp.zeros(3),
            jnp.zeros(3),
            self.physics.kinematics(physics).velocity,
            truncation=zero,
        )
        return State(
            pipeline_state=quad,
            obs=self.observation(quad),
            reward=zero,
            done=zero,
            metrics=metrics,
            info=info,
        )

    def step(self, state: State, action: jax.Array) -> State:
        """One control step: hold the velocity command over the substeps, then eq. 3, eq. 4."""
        if action.shape[-1:] != (3,):
            raise ValueError(f"action must have shape [..., 3] ([Vx, Vy, Vz]); got {action.shape}")
        cfg = self.config
        quad: QuadState = state.pipeline_state
        # A NaN/inf action ends the episode as a crash; the vehicle is given a zero command so that
        # nothing non-finite enters the physics state of this (or, under vmap, any other) episode.
        valid_action = jnp.all(jnp.isfinite(action))
        command = jnp.where(valid_action, jnp.clip(action, -1.0, 1.0), 0.0) * self.velocity_limit

        physics, integral, mean_abs_velocity, min_height, max_tilt, energy = self._fly(
            quad, command
        )
        kinematics = self.physics.kinematics(physics)
        finite = jnp.all(jnp.isfinite(kinematics.position)) & jnp.all(
            jnp.isfinite(kinematics.velocity)
        )
        # A diverged simulation is a crash; keep the last finite state so obs stay finite.
        physics = jax.tree_util.tree_map(
            lambda new, old: jnp.where(finite, new, old), physics, quad.physics
        )
        integral = jnp.where(finite, integral, quad.controller_integral)
        kinematics = self.physics.kinematics(physics)
        position = kinematics.position

        if self.energy is None:
            velocity_for_battery = (
                mean_abs_velocity if cfg.battery_velocity == "measured" else command
            )
            drain = battery_drain(velocity_for_battery, cfg.battery_exponent)  # eq. 3
            battery = quad.battery - drain
            empty = battery <= 0
        else:
            battery, drain, empty = self.energy.finish_step(quad.battery, energy)
        distance = jnp.linalg.norm(quad.goal - position)

        success = distance < cfg.goal_radius
        ground_crash = quad.taken_off & (min_height < self._start_height + GROUND_CONTACT_MARGIN)
        unstable = max_tilt > cfg.tilt_limit
        battery_empty = empty & cfg.battery_terminal
        out_of_bounds = outside_arena(cfg, position, quad.taken_off)
        steps = quad.steps + 1
        previous_distance = quad.distance
        time_limit = steps >= cfg.max_episode_steps
        invalid = ~valid_action | ~finite
        # One reason per episode end, in priority order: a crash or an empty battery in the step that
        # reaches the goal is not a success.
        termination = jnp.select(
            [invalid, ground_crash, unstable, battery_empty, success, out_of_bounds, time_limit],
            [INVALID_ACTION, CRASH, UNSTABLE, BATTERY_EMPTY, SUCCESS, OUT_OF_BOUNDS, TIME_LIMIT],
            RUNNING,
        ).astype(jnp.int32)
        reached = termination == SUCCESS
        crashed_or_empty = is_crash(termination)
        left_arena = termination == OUT_OF_BOUNDS
        terms = self.reward_terms(quad.distance, distance, drain, termination)  # eq. 4
        reward = sum(terms.values())
        truncation = (termination == TIME_LIMIT).astype(jnp.float32)
        done = (termination != RUNNING).astype(jnp.float32)

        quad = quad.replace(
            physics=physics,
            controller_integral=integral,
            battery=battery,
            battery_used=quad.battery_used + drain,
            distance=distance,
            taken_off=quad.taken_off | (position[2] > cfg.arena_z_min),
            steps=steps,
        )
        metrics = {
            **state.metrics,  # what wrappers added (brax's EvalWrapper: 'reward')
            **terms,
            "battery_drain": jnp.asarray(drain, jnp.float32),
            "progress": (previous_distance - distance).astype(jnp.float32),
            "success": reached.astype(jnp.float32),
            "crash": crashed_or_empty.astype(jnp.float32),
            "out_of_bounds": left_arena.astype(jnp.float32),
            "time_limit": truncation,
        }
        info = {
            **state.info,
            **self._step_info(
                quad,
                termination,
                command,
                mean_abs_velocity,
                kinematics.velocity,
                truncation,
                energy,
            ),
        }
        return state.replace(
            pipeline_state=quad,
            obs=self.observation(quad),
            reward=reward.astype(jnp.float32),
            done=done,
            metrics=metrics,
            info=info,
        )

    def reward_terms(
        self,
        previous_distance: jnp.ndarray,
        distance: jnp.ndarray,
        drain: jnp.ndarray,
        termination: jnp.ndarray,
    ) -> dict[str, jnp.ndarray]:
        """Eq. 4's terms of a step that ended for `termination` (envs/episode_reward.py)."""
        return step_reward_terms(self.config, previous_distance, distance, drain, termination)

    def goal_conditioned_reward(
        self,
        obs: jnp.ndarray,
        action: jnp.ndarray,
        next_obs: jnp.ndarray,
        goal: jnp.ndarray,
        termination: jnp.ndarray,
    ) -> tuple[jnp.ndarray, jnp.ndarray]:
        """(reward, terminal) of a stored step recomputed for another `goal` (HER relabelling;
        envs/episode_reward.py)."""
        del action
        return relabelled_reward(self.config, obs, next_obs, goal, termination)

    # --- pieces -------------------------------------------------------------------------------
    def observation(self, quad: QuadState) -> jnp.ndarray:
        """Eq. 1: [x, y, z, goal_x, goal_y, goal_z, battery_level] (no battery when unobserved),
        then goal - position under observation=relative (envs/observation.py)."""
        position = self.physics.kinematics(quad.physics).position
        return make_observation(self.config, position, quad.goal, quad.battery)

    def with_goal(self, obs: jnp.ndarray, goal: jnp.ndarray) -> jnp.ndarray:
        """`obs` rewritten for another goal (HER relabelling; envs/observation.py)."""
        return with_goal(self.config, obs, goal)

    def _fly(self, quad: QuadState, command: jnp.ndarray) -> SubstepFlight:
        """Run the controller and physics for the substeps of one control step (envs/substeps.py)."""
        return self._fly_substeps(
            quad.physics, quad.controller_integral, quad.vehicle, quad.battery, command
        )

    def _substeps_of_one_env(self, physics, controller_integral, vehicle, battery, command):
        return fly_substeps(
            self.physics,
            self.controller,
            self.energy,
            self.substeps,
            physics,
            controller_integral,
            vehicle,
            battery,
            command,
        )

    def _step_info(
        self, quad: QuadState, termination, commanded, measured, velocity, truncation, energy=None
    ) -> dict[str, jnp.ndarray]:
        """The STEP_INFO entries after a step (or a reset): vectors, levels and the reason (under
        rotor_power also the step's electrical energy in J and the lowest terminal voltage of its
        substeps)."""
        info = {
            "termination": jnp.asarray(termination, jnp.int32),
            "position": self.physics.kinematics(quad.physics).position,
            "velocity": jnp.asarray(velocity, jnp.float32),
            "commanded_velocity": jnp.asarray(commanded, jnp.float32),
            "mean_abs_velocity": jnp.asarray(measured, jnp.float32),
            "battery": quad.battery,
            "battery_used": quad.battery_used,
            "distance": quad.distance,
            "truncation": jnp.asarray(truncation, jnp.float32),
        }
        if self.energy is not None:
            if energy is None:  # at reset: nothing drawn, the pack at its open-circuit voltage
                joules, voltage = jnp.zeros(()), self.energy.open_circuit(quad.battery)
            else:
                _, joules, voltage = energy
            info["electrical_energy"] = jnp.asarray(joules, jnp.float32)
            info["min_terminal_voltage"] = jnp.asarray(voltage, jnp.float32)
        return info
