# @package _global_
# Section 4.4: one of 4 well-separated goals per episode, goal in the observation.
# The paper does not list its goals: these are goal A, goal B and their mirror images, all inside
# the arena and at least 10 m apart.
name: multigoal4
env:
  goals: [[-10.0, 10.0, 3.0], [5.0, -10.0, 2.0], [10.0, 10.0, 2.5], [-10.0, -5.0, 4.0]]
  # Beside eq. 1, the unit vector toward the goal: with eq. 1 alone every seed learned 2-3 of the
  # 4 goals and never the others, at any budget (16 seeds: 46% at 300k transitions, 58% at 1M);
  # with goal - position (observation=relative) and critic layer norm, 97% (14/16 seeds) at 1M;
  # with the unit vector and layer norm, every goal of 5/5 CPU seeds at 300k, the last seed first
  # solving at 254k (BENCHMARKS.md, "Findings"). env.observation=eq1 for the paper's observation.
  observation: direction
agent:
  critic_layer_norm: true
total_env_steps: 300000
# HER ("future", her_relabel_prob > 0) is the paper's method; with eq. 4's dense reward it made both
# multi-goal experiments worse here (RESULTS.md), so it is off by default: her_relabel_prob=0.5 to try it.
her_relabel_prob: 0.0
