"""The smallest training run of the tests in tests/training: rigid physics, 4 envs x 3 steps per
iteration (12 transitions), 2 updates per iteration, a budget of 48 transitions (4 iterations)."""

SMALL_RUN = [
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
