"""quadnav_jax: battery-constrained quadcopter navigation with DDPG/TD3 on JAX + MuJoCo MJX."""

import os as _os


def _tune_xla_cpu() -> None:
    """On JAX 0.10's CPU backend, XLA's YNNPACK reduce fusions cost 20-100x more per env above
    ~2k envs and halve MJX's speed at any batch (BENCHMARKS.md, "CPU scaling"); switch them off.
    Only for jaxlib 0.10.x, where the flag is known to exist, and only if the user set none."""
    try:
        from importlib.metadata import version

        jaxlib_version = version("jaxlib")
    except Exception:  # noqa: BLE001 - no jaxlib metadata: leave XLA alone
        return
    flags = _os.environ.get("XLA_FLAGS", "")
    if jaxlib_version.startswith("0.10.") and "ynn_fusion_type" not in flags:
        _os.environ["XLA_FLAGS"] = (flags + " --xla_cpu_experimental_ynn_fusion_type=").strip()


_tune_xla_cpu()
