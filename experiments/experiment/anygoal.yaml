# @package _global_
# Beyond the paper: a goal drawn uniformly in the arena every episode, with HER.
name: anygoal
env:
  goal_sampling: uniform
her_relabel_prob: 0.5
