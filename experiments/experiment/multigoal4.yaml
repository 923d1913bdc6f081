# @package _global_
# Section 4.4: one of 4 well-separated goals per episode, goal in the observation, HER.
# The paper does not list its goals: these are goal A, goal B and their mirror images, all inside
# the arena and at least 10 m apart.
name: multigoal4
env:
  goals: [[-10.0, 10.0, 3.0], [5.0, -10.0, 2.0], [10.0, 10.0, 2.5], [-10.0, -5.0, 4.0]]
her_relabel_prob: 0.5
