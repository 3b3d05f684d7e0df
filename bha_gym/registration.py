"""The environment ids of this project and their registration with gymnasium."""

from __future__ import annotations

ENV_ID = "BHAReach-v0"
ENTRY_POINT = "bha.gym.env:BHAReachEnv"
VECTOR_ENTRY_POINT = "bha.gym.vector_env:BHAReachVectorEnv"  # gymnasium.make_vec(..., vectorization_mode="vector_entry_point")
# 100 steps = 20 s at 5 Hz: the paper's time per target (Sec. IV-A/IV-C), in which the twin settles
# (Sec. II-B). The registry owns the limit: gym.make wraps the env in a TimeLimit, and
# gym.make(ENV_ID, max_episode_steps=N) lengthens or shortens it.
MAX_EPISODE_STEPS = 100


def register_envs() -> None:
    """Register BHAReach-v0 (idempotent; run by ``import bha.gym``)."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT,
                           max_episode_steps=MAX_EPISODE_STEPS)
