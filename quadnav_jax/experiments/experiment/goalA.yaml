# @package _global_
# Section 4.1: from [0, 0, 0] to goal A [-10, 10, 3], battery 200.
name: goalA
env:
  goals: [[-10.0, 10.0, 3.0]]
  # Beside eq. 1, the unit vector toward the goal: with eq. 1 alone the actor holds one heading
  # the whole flight, and whether it passes within the goal's 0.5 m or 1.5 m beside it flips from
  # one evaluation to the next; with it, the actor steers onto the goal (5/5 CPU seeds' final
  # actors on both physics backends, against 4/5 rigid; BENCHMARKS.md, "Findings").
  # env.observation=eq1 (or preset=paper) for the paper's observation.
  observation: direction
# Networks of 2 x 64 and a small pre-tanh penalty on the actor: a third of 2 x 128's compute per
# update, and over rigid-physics CPU seeds 0-9 every best actor and 9 final actors of 10 solve,
# against 8 with 2 x 128 and no penalty (BENCHMARKS.md, "Findings"). goalA_nobattery composes this
# file, so the battery comparison of section 4.2 changes one thing. preset=paper restores Table 1's.
agent:
  actor_hidden_sizes: [64, 64]
  critic_hidden_sizes: [64, 64]
  preactivation_penalty: 0.001
