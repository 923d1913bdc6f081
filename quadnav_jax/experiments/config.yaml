# Entry config of `python -m quadnav_jax.train` and `python -m quadnav_jax.evaluate`.
# Every key and its default comes from quadnav_jax/config/ (RunConfig, EnvConfig, AgentConfig),
# stored as the node `base`; the groups below only override. Choose with e.g.
#   experiment=goalB algo=ddpg preset=paper seed=3 num_envs=128 env.battery_capacity=150
defaults:
  - base
  - algo: td3          # td3 | ddpg
  # The experiment before the preset: a preset's sizes and settings win over an experiment's, so
  # preset=paper is Table 1 whatever the experiment changes (its budget, its learner settings).
  - experiment: goalA  # goalA | goalB | goalA_nobattery | multigoal4 | anygoal | goalA_sparse | anygoal_sparse | energy_long | energy_long_nobattery
  - preset: fast       # training sizes: fast (default, CPU-sized) | paper (Table 1) | gpu
  - _self_
