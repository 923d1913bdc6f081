# @package _global_
# brax's PPO (brax.training.agents.ppo) on the same env, through quadnav_jax.envs.wrap_for_brax:
#   python -m quadnav_jax.apps.train_brax experiment=goalA algo=brax_ppo env.physics=rigid
# Every option and its default: BraxConfig in quadnav_jax/config/tools.py.
brax:
  algorithm: ppo
  num_timesteps: 400000
  learning_rate: 0.0003
  batch_size: 64
  unroll_length: 10
  num_minibatches: 4
  num_updates_per_batch: 4
  entropy_cost: 0.01
