"""BHAReach-v0 as a native Gymnasium vector environment on the batched plants (bha.twin.twin_batch).

    gymnasium.make_vec("BHAReach-v0", num_envs=8, vectorization_mode="vector_entry_point", plant="twin")

The N environments are N BHAReachEnv (bha.gym.env: same arguments, spaces, rewards, flags and info) whose
plants are one batch: on the twin, one physics call per controller tick for all N. Environment k seeded s
gives exactly the episodes of a single BHAReachEnv seeded s (tested against ``vectorization_mode="sync"``):
``reset(seed=s)`` seeds env k with s + k (Gymnasium's convention), or ``seed=[s_0, ...]`` one each.

Autoreset in Gymnasium's default mode (``AutoresetMode.NEXT_STEP``): the step after an episode ended
resets that environment, ignores its action and returns its first observation with reward 0 and no flags.
The time limit comes from the registry (``max_episode_steps``, passed by ``gymnasium.make_vec``).

Pressure actions (``action="pressure"``) hold every twin's set-points open loop for the step
(TwinBatch.hold_pressure), as the single env does. Domain randomisation (``randomize=True``, or
``reset(options={"randomize": True})`` for the episodes that reset starts; autoreset episodes follow the
constructor's default, as a single env reset without options does): env k draws its twin from its own
generator exactly as a single env does, and its twin runs on that variant's model and constants in the
batch (TwinBatch.set_plants); ``parameters[k]`` holds its values. Rendering (``render_mode="rgb_array"``):
env 0's frame, or with ``render_envs=k`` the first k envs' frames tiled row-major in a grid of
``ceil(sqrt(k))`` columns (bha.gym.render.BatchView).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike, NDArray

from bha.gym.env import BHAReachEnv, _position, reset_options


class BHAReachVectorEnv(VectorEnv):
    """N BHAReach-v0 environments on one batched plant.

    Args:
        num_envs: N (>= 1).
        max_episode_steps: truncate an episode after this many steps (None: never).
        threads: the twin batch's physics threads (default: the cores this process may use).
        render_envs: how many envs ``render()`` draws (1: env 0's frame; k: a grid of the first k).
        **kwargs: BHAReachEnv's arguments (plant, action, target_set, tolerance, terminate_on_success,
            render_mode, randomize, ...).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"]}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None, threads: int | None = None,
                 render_envs: int = 1, **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: need an integer >= 1, got {num_envs!r}")
        if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer))
                                              or max_episode_steps < 1):
            raise ValueError(f"max_episode_steps: need an integer >= 1 or None, got {max_episode_steps!r}")
        if isinstance(render_envs, bool) or not isinstance(render_envs, (int, np.integer)) or not 1 <= render_envs <= num_envs:
            raise ValueError(f"render_envs: need an integer in 1..num_envs ({num_envs}), got {render_envs!r}")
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
        self.render_mode, self.render_envs, self._view = e.render_mode, int(render_envs), None
        self.parameters: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]  # each env's episode (BHAReachEnv.parameters)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._targets = np.zeros((self.num_envs, 3))
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._ended = np.zeros(self.num_envs, dtype=bool)
        self._obs: Any = None
        self._started = False
        self._nominal: dict[str, Any] | None = None

    # ---- gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, NDArray], dict[str, Any]]:
        """Reset every environment; ``options={"target": (3,) or (N, 3)}`` fixes the targets,
        ``options={"randomize": bool}`` decides the randomisation of these N episodes."""
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds: list[int | None] = [None if seed is None else int(seed) + k for k in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: need {self.num_envs} seeds, got {len(seeds)}")
        options = dict(options or {})
        randomize = reset_options(options, self.spec_env.randomize, self.spec_env.plant_name, self.spec_env.plant_kwargs)
        targets = None
        if "target" in options:
            targets = np.broadcast_to(np.asarray(options["target"], dtype=np.float64), (self.num_envs, 3))
        for k, s in enumerate(seeds):
            if s is not None or self._rngs[k] is None:
                self._rngs[k], _ = seeding.np_random(s)
        self._obs = self._begin(np.arange(self.num_envs), targets, randomize)
        self._started = True
        return self._observation(self._obs), self._infos(self._obs)

    def step(self, actions: ArrayLike) -> tuple[dict[str, NDArray], NDArray, NDArray, NDArray, dict[str, Any]]:
        if not self._started:
            from gymnasium.error import ResetNeeded

            raise ResetNeeded("step: call reset() before the first step")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 9) or not np.all(np.isfinite(a)):
            raise ValueError(f"actions: need ({self.num_envs}, 9) finite values in [-1, 1], got shape {a.shape}")
        e = self.spec_env
        command = e.box.to_command(a)  # the ending envs step too: their reset below replaces it
        obs = self.plant.step(command) if e.action_kind == "length" else self.plant.hold_pressure(command, self.plant.sample_period)
        self._steps += 1
        restart = np.flatnonzero(self._ended)
        if restart.size:
            first = self._begin(restart, None, e.randomize)  # NEXT_STEP autoreset: their action is ignored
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

    def render(self) -> NDArray[np.uint8] | None:
        """The frame of env 0, or the grid of the first ``render_envs`` envs (module docstring)."""
        if self.render_mode is None:
            return None
        if not self._started:
            from gymnasium.error import ResetNeeded

            raise ResetNeeded("render: call reset() before the first frame")
        if self._view is None:
            from bha.gym.render import BatchView

            e = self.spec_env
            self._view = BatchView(e.plant_name, self.plant, self.render_envs, e.width, e.height, e.ranges)
        k = self.render_envs
        return self._view.frame(self._targets[:k], self._obs.x[:k])

    def __getstate__(self) -> dict[str, Any]:
        # the renderer holds an OpenGL context; render() rebuilds it on the next frame
        return {**self.__dict__, "_view": None}

    def close_extras(self, **kwargs: Any) -> None:
        if self._view is not None:
            self._view.close()
            self._view = None
        self.spec_env.close()

    # ---- internals ------------------------------------------------------------------------------------
    def _begin(self, ids: NDArray[np.intp], targets: NDArray[np.float64] | None, randomize: bool | str) -> Any:
        """New episodes for envs ``ids``: each draws its target, noise seed and (``randomize``) twin as
        BHAReachEnv.reset does; returns their first observations (rows of ``ids``)."""
        variants: dict[int, Any] = {}
        for k in ids:
            rng = self._rngs[k]
            assert rng is not None
            if targets is None:
                self._targets[k] = self.spec_env.targets[int(rng.integers(len(self.spec_env.targets)))]
            else:
                self._targets[k] = _position(targets[k], "options['target']")
            seed = int(rng.integers(2**63))
            if self.spec_env.plant_name == "twin":
                variants[int(k)], self.parameters[k] = self._variant(rng, randomize)
            self.plant.reseed(int(k), seed)
        if variants and any(v is not None or self.plant.members[k] is not self.plant.template for k, v in variants.items()):
            self.plant.set_plants(variants)
        self._steps[ids] = 0
        self._ended[ids] = False
        return self.plant.reset(ids)

    def _variant(self, rng: np.random.Generator, randomize: bool | str) -> tuple[Any, dict[str, Any]]:
        """(the env's twin for the episode or None for the batch's own, its parameter values)."""
        from bha.twin.uncertain import draw, factors, nominal

        if randomize:
            return draw(rng, self.plant.template, randomize)
        if self._nominal is None:
            self._nominal = nominal(self.plant.template, factors())
        return None, dict(self._nominal)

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
