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
agent:
  # A layer-normed critic beside goal A's unit vector toward the goal: 5 rigid-physics CPU seeds
  # solved 5 with the best and 5 with the final actor, first at a median 20.5k transitions; with
  # goal - position in the unit vector's place 5 and 5 as well, first at 86k; with eq. 1 and a
  # plain critic 3 and 2 (BENCHMARKS.md, "Findings"). env.observation=eq1
  # agent.critic_layer_norm=false (or preset=paper) for the paper's.
  critic_layer_norm: true
# The best actor by return, not by battery as goalA: an agent without the battery must not have
# its battery use chosen for it. Ranked by battery, its 5 rigid CPU seeds flew at 138.0 (BENCHMARKS.md,
# "Findings"), close to the battery-aware agent, so the selection, not the learner, would answer
# section 4.2's question.
best_actor_by: return
# Nor does it stop early on a battery figure (goalA's target_battery): on success alone.
target_battery: 0.0
