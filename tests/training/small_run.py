"""The small training runs of the tests in tests/training."""

SMALL_RUN = [  # rigid physics, 4 envs x 3 steps per iteration, 2 updates, 48 transitions
    "env.physics=rigid",
    "num_envs=4",
    "env_steps_per_iteration=3",
    "updates_per_iteration=2",
    "batch_size=8",
    "buffer_size=256",
    "learning_starts=8",
    "env.max_episode_steps=6",
    "total_env_steps=48",
]

# The smoke budget of preset=tiny (quadnav_jax/experiments/preset/tiny.yaml) on goal A, rigid
# physics, a 2-episode final comparison, no progress bar and no compilation cache.
TINY_RUN = [
    "experiment=goalA",
    "preset=tiny",
    "env.physics=rigid",
    "final_eval_episodes=2",
    "progress_bar=false",
    "compilation_cache_dir=",
]
