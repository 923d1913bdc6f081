# @package _global_
# Fidelity to Table 1 / Algorithm 1: one env, one update per env step, batch 32, buffer 5000,
# 2500 episodes, evaluation of 10 episodes every 50 episodes (the best by return), DDPG with OU noise; eq. 1's
# observation, plain critics and no pre-tanh penalty, whatever the experiment sets (it is composed before the preset).
defaults:
  - override /algo: ddpg
num_envs: 1
env_steps_per_iteration: 1
updates_per_iteration: 1
batch_size: 32
buffer_size: 5000
learning_starts: 32
total_env_steps: 0
total_episodes: 2500
eval_every_episodes: 50
eval_episodes: 10
best_actor_by: return  # our reading of the paper's "best model"
target_battery: 0.0  # the paper stops on no battery figure, whatever the experiment sets
env:
  observation: eq1
agent:
  critic_layer_norm: false
  actor_hidden_sizes: [64, 64, 64]
  critic_hidden_sizes: [64, 64, 64]
  preactivation_penalty: 0.0  # Algorithm 1's actor loss, whatever the experiment sets
  actor_lr_final_fraction: 1.0  # Table 1's constant learning rate, whatever the experiment sets
  exploration: ou
  ou_theta: 0.6  # the paper's OU noise, whatever the experiment sets
  ou_sigma: 0.3
