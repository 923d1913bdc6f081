"""The observation's layout (eq. 1 and the goal-relative entries): written once, here."""

from __future__ import annotations

# The observation of eq. 1: [x, y, z, goal_x, goal_y, goal_z, battery] (no battery entry when
# `EnvConfig.observe_battery` is False), followed under `EnvConfig.observation=relative` by the
# goal-relative vector [goal_x - x, goal_y - y, goal_z - z]. The one home of its layout: eq. 1's
# entries keep their places in both layouts.
OBS_POSITION = slice(0, 3)
OBS_GOAL = slice(3, 6)
OBS_BATTERY = 6
OBSERVATION_FEATURES = ("x", "y", "z", "goal_x", "goal_y", "goal_z", "battery")
"""Names of the entries of eq. 1, in order; the battery level exists only where it is observed."""
GOAL_OFFSET_FEATURES = ("goal_dx", "goal_dy", "goal_dz")
"""Names of the goal-relative entries (goal - position) appended by `observation=relative`."""
