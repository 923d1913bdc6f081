# @package _global_
# Section 4.1: from [0, 0, 0] to goal A [-10, 10, 3], battery 200.
name: goalA
env:
  goals: [[-10.0, 10.0, 3.0]]
  # The unit vector toward the goal beside eq. 1, as goal B and the other dense-reward tasks. With
  # eq. 1 alone the actor holds one command the whole flight and flips between passing the goal
  # and reaching it: over MJX seeds 0-15, 14 of 16 final actors solved, and seeds 8-15's periodic
  # evaluations fell below 99% 39 times after their first solve; with the unit vector 16 of 16,
  # and once, at the same battery (seeds 8-15: 137.5 against 137.1; BENCHMARKS.md, "Findings").
  # env.observation=eq1 (or preset=paper) for the paper's.
  observation: direction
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
# "Findings"). preset=paper restores the return.
best_actor_by: success_battery
total_env_steps: 300000
# A run that stops early (the README command) stops at a 100% evaluation whose flights used at
# most 140.0, 3% above the straight line's 135.9 (RESULTS.md). On success alone it stopped at its
# first 100% actor, which with the unit vector flew the 100 test episodes of seed 0 at 148.4 (MJX)
# and 193.6 (rigid); with this target at 140.7 and 138.2, 63k and 217k transitions later
# (BENCHMARKS.md, "Findings"). preset=paper stops on success alone.
target_battery: 140.0
