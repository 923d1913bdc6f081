"""Data parallelism over every device JAX sees, with jax.sharding (not pmap).

Envs, their noise and the replay buffer's env rows are split over a 1-D mesh axis "data";
network parameters, optimiser state and scalars are replicated. XLA inserts the collectives
(the replay sample gathers across devices; gradients are computed on the replicated batch).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def carry_shardings(carry: Any, num_envs: int, mesh: Mesh) -> Any:
    """Per leaf: split the leading env axis over "data" where it has one, else replicate."""

    def spec(leaf):
        if getattr(leaf, "ndim", 0) >= 1 and leaf.shape[0] == num_envs:
            return NamedSharding(mesh, PartitionSpec("data"))
        return NamedSharding(mesh, PartitionSpec())

    return jax.tree_util.tree_map(spec, carry)


def shard_for_devices(
    carry_like: Any, block: Callable, num_envs: int
) -> tuple[Callable[[Any], Any], Callable]:
    """(place, jitted): `place(carry)` puts a carry on all devices; `jitted` is
    `block(carry, n) -> (carry, summary)` (training/loop.py's `run_iterations`, or the driver's
    block with its finiteness check) jitted with the carry donated and stable shardings.
    `carry_like` may be the carry or its `jax.eval_shape`, so the block can be compiled before the
    carry exists."""
    devices = jax.devices()
    if len(devices) == 1:
        return (lambda carry: carry), jax.jit(block, donate_argnums=0)
    if num_envs % len(devices):
        raise ValueError(f"num_envs={num_envs} must be a multiple of the {len(devices)} devices")
    mesh = Mesh(np.asarray(devices), ("data",))
    shardings = carry_shardings(carry_like, num_envs, mesh)
    replicated = NamedSharding(mesh, PartitionSpec())
    # Fixed output shardings: the next call sees exactly the input layout, so nothing recompiles.
    jitted = jax.jit(
        block,
        in_shardings=(shardings, replicated),
        out_shardings=(shardings, replicated),
        donate_argnums=0,
    )
    return (lambda carry: jax.device_put(carry, shardings)), jitted
