# @package _global_
# Section 4.2: goal A without the battery constraint: battery neither observed, nor terminal, nor
# in the reward; it is still measured, so battery used is comparable.
name: goalA_nobattery
env:
  goals: [[-10.0, 10.0, 3.0]]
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
  actor_hidden_sizes: [64, 64]
  critic_hidden_sizes: [64, 64]
  preactivation_penalty: 0.001
