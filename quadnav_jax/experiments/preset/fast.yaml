# @package _global_
# The default, CPU-sized: many envs, big batches, a large buffer. Differences from Table 1 and why
# are listed in README.md ("Learners and presets"). Defaults live in quadnav_jax/config/.
{}
