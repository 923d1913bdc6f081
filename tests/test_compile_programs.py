"""benchmarks/compile_programs.py: its unrolled Threefry hash gives jax's bits."""

import jax
import numpy as np
from jax.extend.random import threefry2x32_p

from benchmarks.compile_programs import sizes
from quadnav_jax.runtime import unrolled_threefry


def test_unrolled_threefry_matches_the_known_answers_and_jax():
    # Random123's known-answer vectors for Threefry-2x32 with 20 rounds.
    for key, count, expected in (
        ((0, 0), (0, 0), (0x6B200159, 0x99BA4EFE)),
        ((0xFFFFFFFF,) * 2, (0xFFFFFFFF,) * 2, (0x1CB996FC, 0xBB002BE7)),
        ((0x13198A2E, 0x03707344), (0x243F6A88, 0x85A308D3), (0xC4923A9C, 0x483DF7A0)),
    ):
        with np.errstate(over="ignore"):
            got = unrolled_threefry(*(np.uint32(v) for v in key + count))
        assert tuple(int(v) for v in got) == expected
    rng = np.random.default_rng(0)
    k1, k2 = (np.uint32(v) for v in rng.integers(0, 2**32, 2))
    x1, x2 = (rng.integers(0, 2**32, 1000).astype(np.uint32) for _ in range(2))
    reference = jax.jit(lambda *a: threefry2x32_p.bind(*a))(k1, k2, x1, x2)  # jax's lowering
    with np.errstate(over="ignore"):
        ours = unrolled_threefry(k1, k2, x1, x2)
    assert all(np.array_equal(np.asarray(r), o) for r, o in zip(reference, ours, strict=True))


def test_sizes_count_the_threefry_loops_of_a_program():
    def draws(key):
        a, b = jax.random.split(key)
        return jax.random.normal(a, (3,)), jax.random.uniform(b, (5, 2))

    lowered = jax.jit(draws).lower(jax.random.PRNGKey(0))
    counted = sizes(lowered.as_text(), lowered.compile().as_text())
    # One hash per distinct shape of bits: the split and the two draws.
    assert counted["threefry_loops"] == 3 and counted["stablehlo_whiles"] == 3
    assert counted["hlo_fusions"] > 0
