"""The observation's layout (eq. 1 and the goal-dependent entries): written once, here."""

from __future__ import annotations

# The observation of eq. 1: [x, y, z, goal_x, goal_y, goal_z, battery] (no battery entry when
# `EnvConfig.observe_battery` is False), followed by the entries `EnvConfig.observation` appends
# (GOAL_FEATURES). The one home of its layout: eq. 1's entries keep their places in every layout.
OBS_POSITION = slice(0, 3)
OBS_GOAL = slice(3, 6)
OBS_BATTERY = 6
OBSERVATION_FEATURES = ("x", "y", "z", "goal_x", "goal_y", "goal_z", "battery")
"""Names of the entries of eq. 1, in order; the battery level exists only where it is observed."""
GOAL_OFFSET_FEATURES = ("goal_dx", "goal_dy", "goal_dz")
"""Names of the goal-relative entries (goal - position) appended by `observation=relative`."""
GOAL_DIRECTION_FEATURES = ("goal_ux", "goal_uy", "goal_uz")
"""Names of the unit vector from the position toward the goal, (goal - position) / distance,
appended by `observation=direction`."""
GOAL_FEATURES = {"eq1": (), "relative": GOAL_OFFSET_FEATURES, "direction": GOAL_DIRECTION_FEATURES}
"""What each `EnvConfig.observation` appends to eq. 1. 'relative' is a linear function of eq. 1's
entries (a first layer could learn it); 'direction' is not: it turns fastest near the goal, where
the last metres are flown, so a policy can steer onto the goal instead of flying a fixed
heading that may pass it (BENCHMARKS.md, "Findings")."""
