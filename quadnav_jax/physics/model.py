"""The MJCF quadrotor, loaded once, and the vehicle constants every other module reads from it."""

from __future__ import annotations

import dataclasses
import functools
import math
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from quadnav_jax.config import ConfigError, EnvConfig

# Package data (quadnav_jax/assets/), so a wheel finds it wherever it is installed; the checkout's
# top-level assets/ is a link to the same folder.
DEFAULT_MODEL_PATH = str(resources.files("quadnav_jax") / "assets" / "quadrotor.xml")

BODY_NAME = "quadrotor"
ROTOR_SITES = ("rotor_0", "rotor_1", "rotor_2", "rotor_3")


def resolve_model_path(path: str | None) -> str:
    """Absolute path of an MJCF file; `None` or "default" means the packaged quadrotor.xml.
    A relative path is read from the working directory, else from the package folder."""
    if path in (None, "", "default"):
        return DEFAULT_MODEL_PATH
    candidate = Path(path).expanduser()
    if not candidate.is_absolute() and not candidate.exists():
        candidate = Path(DEFAULT_MODEL_PATH).parents[1] / path
    if not candidate.is_file():
        raise FileNotFoundError(f"MJCF model {path!r} not found (looked at {candidate})")
    return str(candidate.resolve())


@functools.lru_cache(maxsize=8)
def load_mj_model(path: str | None = None) -> mujoco.MjModel:
    """Parse the MJCF once per path (cached): the model is never rebuilt per step or per env."""
    return mujoco.MjModel.from_xml_path(resolve_model_path(path))


@dataclasses.dataclass(frozen=True)
class QuadrotorSpec:
    """Vehicle constants read from the MJCF: the one source of truth for controller and physics."""

    mass: float
    inertia: tuple[float, float, float]
    rotor_positions: tuple[tuple[float, float, float], ...]  # body frame, metres
    yaw_torque_coefficients: tuple[float, ...]  # N m of yaw reaction per N of thrust
    thrust_min: float
    thrust_max: float
    timestep: float
    gravity: float
    rest_height: float  # height of the body frame when standing on its feet
    body_id: int

    @property
    def hover_thrust_per_rotor(self) -> float:
        """Thrust per rotor that balances gravity at nominal mass."""
        return self.mass * self.gravity / len(self.rotor_positions)

    @property
    def thrust_to_weight(self) -> float:
        """Maximum total thrust over nominal weight."""
        return self.thrust_max * len(self.rotor_positions) / (self.mass * self.gravity)

    def mixer_matrix(self) -> np.ndarray:
        """Matrix M with [collective thrust, tau_x, tau_y, tau_z] = M @ rotor_thrusts."""
        pos = np.asarray(self.rotor_positions)
        # Torque of a thrust f along body z applied at r is r x (0, 0, f) = (r_y f, -r_x f, 0).
        return np.stack(
            [np.ones(len(pos)), pos[:, 1], -pos[:, 0], np.asarray(self.yaw_torque_coefficients)]
        )


def _rest_height(model: mujoco.MjModel, body_id: int) -> float:
    """Height of the body frame above the floor when the lowest collision geom touches it."""
    lowest = np.inf
    for geom in range(model.ngeom):
        if model.geom_bodyid[geom] != body_id or model.geom_contype[geom] == 0:
            continue
        if model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_SPHERE:
            raise ValueError("collision geoms of the quadrotor must be spheres (its feet)")
        lowest = min(lowest, model.geom_pos[geom][2] - model.geom_size[geom][0])
    if not np.isfinite(lowest):
        raise ValueError("the quadrotor has no collision geom to stand on")
    return float(-lowest)


@functools.lru_cache(maxsize=8)
def quadrotor_spec(path: str | None = None) -> QuadrotorSpec:
    """Read the vehicle constants out of the MJCF (mass, inertia, rotors, limits, timestep)."""
    model = load_mj_model(path)
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, BODY_NAME)
    if body_id < 0:
        raise ValueError(f"MJCF has no body named {BODY_NAME!r}")
    if model.nu != len(ROTOR_SITES):
        raise ValueError(f"expected {len(ROTOR_SITES)} thrust actuators, found {model.nu}")
    rotor_positions, yaw_coefficients = [], []
    for actuator, site_name in enumerate(ROTOR_SITES):
        site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site_name)
        if model.actuator_trnid[actuator, 0] != site_id:
            raise ValueError(f"actuator {actuator} must drive site {site_name!r}")
        gear = model.actuator_gear[actuator]
        if not np.allclose(gear[:3], [0, 0, 1]):
            raise ValueError("thrust actuators must push along the rotor site's z axis")
        rotor_positions.append(tuple(float(v) for v in model.site_pos[site_id]))
        yaw_coefficients.append(float(gear[5]))
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    if not (np.allclose(low, low[0]) and np.allclose(high, high[0])):
        raise ValueError("all rotors must share one thrust range")
    return QuadrotorSpec(
        mass=float(model.body_mass[body_id]),
        inertia=tuple(float(v) for v in model.body_inertia[body_id]),
        rotor_positions=tuple(rotor_positions),
        yaw_torque_coefficients=tuple(yaw_coefficients),
        thrust_min=float(low[0]),
        thrust_max=float(high[0]),
        timestep=float(model.opt.timestep),
        gravity=float(-model.opt.gravity[2]),
        rest_height=_rest_height(model, body_id),
        body_id=int(body_id),
    )


def check_env_model(env_config: EnvConfig) -> None:
    """ConfigError naming the key unless `env.model_path` is a readable MJCF of the quadrotor and
    `env.control_period` a whole number of its timestep: the config checks the MJCF alone cannot
    make (quadnav_jax.config reads no files), run before anything is written or compiled."""
    try:
        timestep = quadrotor_spec(env_config.model_path).timestep
    except FileNotFoundError as err:
        raise ConfigError(f"env.model_path={env_config.model_path!r}: {err}") from None
    except ValueError as err:  # mujoco's parse errors are ValueErrors, on several lines
        raise ConfigError(
            f"env.model_path={env_config.model_path!r} is not an MJCF of the quadrotor: "
            + " ".join(str(err).split())
        ) from None
    substeps = env_config.control_period / timestep
    if abs(substeps - round(substeps)) > 1e-6 or round(substeps) < 1:
        below, above = (
            max(1, math.floor(substeps)) * timestep,
            max(1, math.ceil(substeps)) * timestep,
        )
        raise ConfigError(
            f"env.control_period={env_config.control_period} must be a whole number of the model's "
            f"timestep {timestep} s (env.model_path={env_config.model_path!r}), e.g. {below:g} or {above:g}"
        )
