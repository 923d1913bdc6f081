# @package _global_
# Section 4.1: the nearby goal B [5, -10, 2], battery 200.
name: goalB
env:
  goals: [[5.0, -10.0, 2.0]]
  # Beside eq. 1, the unit vector toward the goal, with which an actor steers onto the goal instead
  # of holding a heading that may pass it: 5/5 CPU seeds, best and final actor, first solved at a
  # median 20.5k transitions (49k with goal - position, which had 15 of 16 rigid-physics seeds
  # solve goal B where eq. 1 alone had 12 of 16; BENCHMARKS.md, "Findings").
  # env.observation=eq1 for the paper's.
  observation: direction
