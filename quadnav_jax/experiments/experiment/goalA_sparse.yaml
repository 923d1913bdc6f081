# @package _global_
# Beyond the paper: goal A with the sparse variant of eq. 4 (env.reward=sparse: +50 on reaching the
# goal, -5 on a failure, no progress and no battery term). Without the progress term a learner
# sees a reward only in the episodes that happen to end within 0.5 m of the goal; hindsight
# relabelling (HER, "future", section 4.4) turns every episode into a success for the positions it
# reached, the case HER is made for. HER is on here; her_relabel_prob=0 is the learner without it.
name: goalA_sparse
env:
  goals: [[-10.0, 10.0, 3.0]]
  reward: sparse
  # Goal - position beside eq. 1: a goal relabelled 2 m away teaches the flight to a goal 14 m away
  # in the same feature (env.observation=eq1 for the paper's; BENCHMARKS.md, "Findings").
  observation: relative
agent:
  # HER can only relabel with positions the exploration reached. Table 1's OU noise (theta 0.6 per
  # control step, sigma 0.3) forgets its direction within two steps and drifts ~0.8 m per axis in
  # a 40-step episode, so the actor's own direction decides where every flight goes: all
  # relabelled goals lie on it and nothing teaches another. theta 0.15 keeps a direction for ~7
  # steps and sigma 0.6 outweighs the actor (drift ~5.6 m per axis): relabelled goals all around
  # (BENCHMARKS.md, "Findings").
  ou_theta: 0.15
  ou_sigma: 0.6
her_relabel_prob: 0.8
