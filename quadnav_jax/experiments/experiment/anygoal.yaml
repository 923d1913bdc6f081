# @package _global_
# Beyond the paper: a goal drawn uniformly in the arena every episode.
name: anygoal
env:
  goal_sampling: uniform
  # Beside eq. 1, goal - position, and a layer-normed critic (as multigoal4): 5 rigid-physics CPU
  # seeds reached 99% [98%, 100%] (best actor) and 100% [99%, 100%] (final actor) with them,
  # against 84% and 82% with eq. 1 and a plain critic (BENCHMARKS.md, "Findings").
  # env.observation=eq1 agent.critic_layer_norm=false (or preset=paper) for the paper's.
  observation: relative
agent:
  critic_layer_norm: true
# HER ("future", her_relabel_prob > 0) is the paper's method; with eq. 4's dense reward it made both
# multi-goal experiments worse here (RESULTS.md), so it is off by default: her_relabel_prob=0.5 to try it.
her_relabel_prob: 0.0
