# @package _global_
# Beyond the paper: anygoal (a goal drawn uniformly in the arena every episode) with the sparse
# variant of eq. 4 (env.reward=sparse: +50 on reaching the goal, -5 on a failure, no progress and
# no battery term): goal-conditioned reaching with a sparse reward, the setting of the HER paper.
# HER ("future", section 4.4) is on here; her_relabel_prob=0 is the learner without it.
name: anygoal_sparse
env:
  goal_sampling: uniform
  reward: sparse
  # Goal - position beside eq. 1, and OU noise that keeps its direction: as in goalA_sparse.yaml.
  observation: relative
agent:
  ou_theta: 0.15
  ou_sigma: 0.6
her_relabel_prob: 0.8
