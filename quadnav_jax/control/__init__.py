"""Low-level velocity control and the classical position baselines."""

from quadnav_jax.control.velocity_controller import VelocityController

__all__ = ["VelocityController"]
