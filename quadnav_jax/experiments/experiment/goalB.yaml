# @package _global_
# Section 4.1: the nearby goal B [5, -10, 2], battery 200.
name: goalB
env:
  goals: [[5.0, -10.0, 2.0]]
  # Beside eq. 1, the unit vector toward the goal, as goal A (goalA.yaml): goal - position had
  # 15 of 16 rigid-physics seeds solve goal B, eq. 1 alone 12 of 16; the unit vector 5/5 CPU
  # seeds, best and final actor (BENCHMARKS.md, "Findings"). env.observation=eq1 for the paper's.
  observation: direction
