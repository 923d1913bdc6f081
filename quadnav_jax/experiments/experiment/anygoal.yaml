# @package _global_
# Beyond the paper: a goal drawn uniformly in the arena every episode.
name: anygoal
env:
  goal_sampling: uniform
  # Beside eq. 1, the unit vector toward the goal (as goalB), and a layer-normed critic: 5 rigid-
  # physics CPU seeds reached 99.4% (best actor; one seed 97%) and 100% (final actor), first at a
  # median 48.6k transitions; with goal - position in its place 99% and 100%, first at 107k; with
  # eq. 1 and a plain critic 84% and 82% (BENCHMARKS.md, "Findings").
  # env.observation=eq1 agent.critic_layer_norm=false (or preset=paper) for the paper's.
  observation: direction
agent:
  critic_layer_norm: true
# HER ("future", her_relabel_prob > 0) is the paper's method; with eq. 4's dense reward it made both
# multi-goal experiments worse here (RESULTS.md), so it is off by default: her_relabel_prob=0.5 to try it.
her_relabel_prob: 0.0
