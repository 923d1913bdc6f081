# @package _global_
# Section 4.2: goal A without the battery constraint: battery neither observed, nor terminal, nor
# in the reward; it is still measured, so battery used is comparable. Everything else is goalA's
# (its goal and its learner), so the paper's battery comparison changes one thing.
defaults:
  - goalA
  - _self_
name: goalA_nobattery
env:
  observe_battery: false
  battery_terminal: false
  battery_in_reward: false
  # Beside eq. 1, goal - position, and a layer-normed critic: 5 rigid-physics CPU seeds solved 4
  # with the best and 4 with the final actor, against 3 and 2 with eq. 1 and a plain critic;
  # with goalA's networks of 2 x 64 and pre-tanh penalty too, 5 and 5 (BENCHMARKS.md,
  # "Findings"). env.observation=eq1 agent.critic_layer_norm=false (or preset=paper) for the
  # paper's.
  observation: relative
agent:
  critic_layer_norm: true
