"""The environment ids of this project and their registration with gymnasium."""

from __future__ import annotations

ENV_ID = "BHAReach-v0"
ENTRY_POINT = "bha_gym.env:BHAReachEnv"


def register_envs() -> None:
    """Register BHAReach-v0 (idempotent). Named by the ``gymnasium.envs`` entry point in pyproject.toml.

    No ``max_episode_steps``: the environment truncates itself (``max_steps``), so the unwrapped
    environment is the whole task.
    """
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT)
