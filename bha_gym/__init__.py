"""BHAReach-v0: the BHA (MuJoCo twin or CC plant) as a Gymnasium environment (issue 12).

Needs the ``gym`` extra (``pip install 'bha-twin[gym]'``). Importing this package registers the
environment; an installed package registers it on ``import gymnasium`` already (_bha_gym_hook.py).
``bha_gym.env`` is the environment, ``bha_gym.baseline`` the goal-babbling baseline policy.
"""

try:
    import gymnasium  # noqa: F401
except ImportError as exc:  # the core install has no gymnasium
    raise ImportError("bha_gym needs gymnasium: pip install 'bha-twin[gym]' (or '.[gym]' in a clone)") from exc

from bha_gym.registration import ENV_ID, register_envs

register_envs()

__all__ = ["ENV_ID", "register_envs"]
