# @package _global_
# Section 4.1: from [0, 0, 0] to goal A [-10, 10, 3], battery 200.
name: goalA
env:
  goals: [[-10.0, 10.0, 3.0]]
  # The observation is eq. 1's alone (EnvConfig's default), unlike the other experiments with the
  # dense reward. With the unit vector toward
  # the goal beside it (env.observation=direction) the actor steers onto the goal, and every final
  # actor of 5 CPU seeds solved it on both physics backends (4/5 rigid with eq. 1), but the flight
  # costs more: 140.3 over 5 rigid seeds against 139.5, and the README command with
  # env.physics=rigid stopped at its first 100% evaluation on an actor using 150.3 against 138.4
  # (BENCHMARKS.md, "Findings").
# Networks of 2 x 64 and a small pre-tanh penalty on the actor: a third of 2 x 128's compute per
# update, and over rigid-physics CPU seeds 0-9 every best actor and 9 final actors of 10 solve,
# against 8 with 2 x 128 and no penalty (BENCHMARKS.md, "Findings"). goalA_nobattery composes this
# file, so the battery comparison of section 4.2 changes one thing. preset=paper restores Table 1's.
agent:
  actor_hidden_sizes: [64, 64]
  critic_hidden_sizes: [64, 64]
  preactivation_penalty: 0.001
# The best actor by success, then battery used (the return ranks battery poorly), and 300k
# transitions: over CPU seeds 0-4 the best actors flew the held-out episodes at 136.5 (rigid) and
# 138.2 (MJX) against the straight line's 135.9; by return at 200k, 139.5 and 144.6 (BENCHMARKS.md,
# "Findings"). A run that stops at its first 100% evaluation (target_success) keeps that actor
# under either rule, so the README command is unchanged. preset=paper restores the return.
best_actor_by: success_battery
total_env_steps: 300000
