# @package _global_
# brax's SAC (brax.training.agents.sac) on the same env, through quadnav_jax.envs.wrap_for_brax:
#   python -m quadnav_jax.apps.train_brax experiment=goalA algo=brax_sac env.physics=rigid
# Every option and its default: BraxConfig in quadnav_jax/config/tools.py. Rewards scaled by 10: the
# per-step terms of eq. 4 are small beside SAC's entropy term.
brax:
  algorithm: sac
  num_timesteps: 200000
  learning_rate: 0.001
  reward_scaling: 10.0
  batch_size: 256
  grad_updates_per_step: 8
  min_replay_size: 2048
  max_replay_size: 200000
