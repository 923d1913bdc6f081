"""benchmarks/goal_diagnosis.py reads its failure flags from the stored termination reasons."""

import numpy as np

from benchmarks.goal_diagnosis import _Block
from quadnav_jax.envs import terminations as t
from quadnav_jax.training.replay import StoredTransition


def test_block_flags_follow_the_termination_reasons():
    """Failed = an episode end whose reason is a crash, instability, empty battery or leaving the
    arena; left_arena = only the last; success, time limit and running steps are neither."""
    codes = np.array(
        [t.RUNNING, t.SUCCESS, t.CRASH, t.UNSTABLE, t.BATTERY_EMPTY, t.OUT_OF_BOUNDS, t.TIME_LIMIT]
    )
    ended = (codes != t.RUNNING).astype(np.float32)
    n = len(codes)
    stored = StoredTransition(
        obs=np.zeros((n, 6), np.float32),
        action=np.zeros((n, 3), np.float32),
        reward=np.zeros(n, np.float32),
        next_obs=np.zeros((n, 6), np.float32),
        terminal=ended * (codes != t.TIME_LIMIT),
        episode_end=ended,
        termination=codes,
    )
    block = _Block(stored)
    np.testing.assert_array_equal(block.failed, [False, False, True, True, True, True, False])
    np.testing.assert_array_equal(
        block.left_arena, [False, False, False, False, False, True, False]
    )
