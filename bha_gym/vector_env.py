"""BHAReach-v0 as a native Gymnasium vector environment on the batched plants (bha.twin.twin_batch).

    gymnasium.make_vec("BHAReach-v0", num_envs=8, vectorization_mode="vector_entry_point", plant="twin")

The N environments are N BHAReachEnv (bha.gym.env: same arguments, spaces, rewards, flags and info) whose
plants are one batch: on the twin, one physics call per controller tick for all N. Environment k seeded s
gives exactly the episodes of a single BHAReachEnv seeded s (tested against ``vectorization_mode="sync"``):
``reset(seed=s)`` seeds env k with s + k (Gymnasium's convention), or ``seed=[s_0, ...]`` one each.

Autoreset in Gymnasium's default mode (``AutoresetMode.NEXT_STEP``): the step after an episode ended
resets that environment, ignores its action and returns its first observation with reward 0 and no flags.
The time limit comes from the registry (``max_episode_steps``, passed by ``gymnasium.make_vec``).
No rendering here (use the single env); ``action="pressure"`` is not batched yet.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike, NDArray

from bha.gym.env import BHAReachEnv, _position


class BHAReachVectorEnv(VectorEnv):
    """N BHAReach-v0 environments on one batched plant.

    Args:
        num_envs: N (>= 1).
        max_episode_steps: truncate an episode after this many steps (None: never).
        threads: the twin batch's physics threads (default: the cores this process may use).
        **kwargs: BHAReachEnv's arguments (plant, target_set, tolerance, terminate_on_success, ...).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None, threads: int | None = None, **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: need an integer >= 1, got {num_envs!r}")
        if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer))
                                              or max_episode_steps < 1):
            raise ValueError(f"max_episode_steps: need an integer >= 1 or None, got {max_episode_steps!r}")
        if kwargs.get("render_mode") is not None:
            raise ValueError("render_mode: the vector env does not render; render a single BHAReachEnv")
        if kwargs.get("action", "length") != "length":
            raise ValueError("action: the vector env takes length actions only (pressure actions: the single env)")
        # One single env holds the checked arguments, spaces, action box and targets: nothing is defined twice.
        self.spec_env = BHAReachEnv(**kwargs)
        e = self.spec_env
        from bha.twin.plants import make_plant

        plant_kwargs = dict(e.plant_kwargs)  # with a twin_params file's values, read once by the single env
        if e.plant_name == "twin" and threads is not None:
            plant_kwargs["threads"] = threads
        self.plant = make_plant(e.plant_name, seed=0, n=int(num_envs), sample_period=e.plant.sample_period, **plant_kwargs)
        self.num_envs = int(num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.tolerance, self.terminate_on_success = e.tolerance, e.terminate_on_success
        self.single_observation_space, self.single_action_space = e.observation_space, e.action_space
        self.observation_space = batch_space(e.observation_space, self.num_envs)
        self.action_space = batch_space(e.action_space, self.num_envs)
        self.metadata = {**self.metadata, "render_fps": e.metadata["render_fps"]}
        self.render_mode = None
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._targets = np.zeros((self.num_envs, 3))
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._ended = np.zeros(self.num_envs, dtype=bool)
        self._obs: Any = None
        self._started = False

    # ---- gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, NDArray], dict[str, Any]]:
        """Reset every environment; ``options={"target": (3,) or (N, 3)}`` fixes the targets."""
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds: list[int | None] = [None if seed is None else int(seed) + k for k in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: need {self.num_envs} seeds, got {len(seeds)}")
        options = dict(options or {})
        unknown = sorted(set(options) - {"target"})
        if unknown:
            raise ValueError(f"options: unknown key(s) {unknown}; the only option is 'target'")
        targets = None
        if "target" in options:
            targets = np.broadcast_to(np.asarray(options["target"], dtype=np.float64), (self.num_envs, 3))
        for k, s in enumerate(seeds):
            if s is not None or self._rngs[k] is None:
                self._rngs[k], _ = seeding.np_random(s)
        self._obs = self._begin(np.arange(self.num_envs), targets)
        self._started = True
        return self._observation(self._obs), self._infos(self._obs)

    def step(self, actions: ArrayLike) -> tuple[dict[str, NDArray], NDArray, NDArray, NDArray, dict[str, Any]]:
        if not self._started:
            from gymnasium.error import ResetNeeded

            raise ResetNeeded("step: call reset() before the first step")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 9) or not np.all(np.isfinite(a)):
            raise ValueError(f"actions: need ({self.num_envs}, 9) finite values in [-1, 1], got shape {a.shape}")
        box = self.spec_env.box
        obs = self.plant.step(box.to_command(a))  # the ending envs step too: their reset below replaces it
        self._steps += 1
        restart = np.flatnonzero(self._ended)
        if restart.size:
            first = self._begin(restart, None)  # NEXT_STEP autoreset: their action is ignored
            for name in ("q", "x", "t", "saturated", "pressure"):
                col = getattr(obs, name)
                if col is not None:
                    col[restart] = getattr(first, name)
        self._obs = obs
        distance = self._distance(obs)
        reward = -distance
        terminated = (distance < self.tolerance) & self.terminate_on_success
        truncated = np.zeros(self.num_envs, dtype=bool) if self.max_episode_steps is None else self._steps >= self.max_episode_steps
        reward[restart], terminated[restart], truncated[restart] = 0.0, False, False
        self._ended = terminated | truncated
        return self._observation(obs), reward, terminated, truncated, self._infos(obs, distance)

    def compute_reward(self, achieved_goal: ArrayLike, desired_goal: ArrayLike, info: Any = None) -> NDArray[np.float64] | float:
        return self.spec_env.compute_reward(achieved_goal, desired_goal, info)

    def compute_terminated(self, achieved_goal: ArrayLike, desired_goal: ArrayLike, info: Any = None) -> NDArray[np.bool_] | bool:
        return self.spec_env.compute_terminated(achieved_goal, desired_goal, info)

    def compute_truncated(self, achieved_goal: ArrayLike, desired_goal: ArrayLike, info: Any = None) -> NDArray[np.bool_] | bool:
        return self.spec_env.compute_truncated(achieved_goal, desired_goal, info)

    def close_extras(self, **kwargs: Any) -> None:
        self.spec_env.close()

    # ---- internals ------------------------------------------------------------------------------------
    def _begin(self, ids: NDArray[np.intp], targets: NDArray[np.float64] | None) -> Any:
        """New episodes for envs ``ids``: each draws its target and noise seed as BHAReachEnv.reset does;
        returns their first observations (rows of ``ids``)."""
        for k in ids:
            rng = self._rngs[k]
            assert rng is not None
            if targets is None:
                self._targets[k] = self.spec_env.targets[int(rng.integers(len(self.spec_env.targets)))]
            else:
                self._targets[k] = _position(targets[k], "options['target']")
            self.plant.reseed(int(k), int(rng.integers(2**63)))
        self._steps[ids] = 0
        self._ended[ids] = False
        return self.plant.reset(ids)

    def _distance(self, obs: Any) -> NDArray[np.float64]:
        # row by row, as the single env computes it: a batched norm may differ in the last bit
        return np.array([np.linalg.norm(x - t) for x, t in zip(obs.x, self._targets)])

    def _observation(self, obs: Any) -> dict[str, NDArray[np.float64]]:
        parts = [obs.q] + ([obs.pressure] if self.spec_env.plant_name == "twin" else [])
        return {"observation": np.concatenate(parts, axis=1), "achieved_goal": obs.x.copy(), "desired_goal": self._targets.copy()}

    def _infos(self, obs: Any, distance: NDArray[np.float64] | None = None) -> dict[str, Any]:
        d = self._distance(obs) if distance is None else distance  # step computed it already: once per step
        out = {"distance": d, "is_success": d < self.tolerance, "saturated": np.asarray(obs.saturated, dtype=bool), "time": np.asarray(obs.t, dtype=np.float64)}
        mask = np.ones(self.num_envs, dtype=bool)  # Gymnasium's vector info layout: every env reports every key
        return {**out, **{f"_{k}": mask.copy() for k in list(out)}}
