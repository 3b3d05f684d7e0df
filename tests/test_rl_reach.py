"""The RL baseline (benchmarks/rl_reach.py, the rl extra): SB3's env checker, the vectorised evaluation,
a smoke run and its bad input. Skipped when stable-baselines3 is not installed (the test extra leaves it
out: it brings torch)."""

import json

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra is not installed")
pytest.importorskip("stable_baselines3", reason="the rl extra is not installed (pip install '.[rl]')")

import bha.gym  # noqa: E402,F401 - registers BHAReach-v0
from benchmarks import rl_reach  # noqa: E402


@pytest.mark.parametrize("kw", [{"plant": "cc"}, {"plant": "twin"}, {"plant": "twin", "action": "pressure"}])
def test_sb3_check_env_passes(kw):
    """On env.unwrapped: SB3's checker calls compute_reward on the object it is given, and Gymnasium >= 1.0
    wrappers (the made env's TimeLimit) do not forward it (docs/USAGE.md)."""
    from stable_baselines3.common.env_checker import check_env

    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning of the checker fails the test too
        check_env(gymnasium.make("BHAReach-v0", **kw).unwrapped)


class _Zero:
    def predict(self, obs, deterministic=True):
        return np.zeros((len(obs["desired_goal"]), 9), dtype=np.float32), None


def test_evaluation_on_the_vector_env_equals_single_envs():
    from bha.gym.env import BHAReachEnv
    from bha.learning.targets import load_targets

    targets = load_targets().targets[:3]
    got = rl_reach.evaluate(_Zero(), "cc", targets, 6)
    want = []
    for k, t in enumerate(targets):
        env = BHAReachEnv(plant="cc")
        env.reset(seed=k, options={"target": t})
        for _ in range(6):
            info = env.step(np.zeros(9, dtype=np.float32))[4]
        want.append(info["distance"])
    assert np.array_equal(got, want) and np.all(got > 0)


def test_quick_run_trains_and_reports(tmp_path, capsys):
    out = tmp_path / "rl.json"
    assert rl_reach.main(["--quick", "--json", "--out", str(out)]) == 0
    r = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert r == json.loads(out.read_text())
    assert r["algo"] == "sac-her" and r["steps"] == 300 and r["targets"] == 8 and r["heldout_targets"] == 8
    assert 0.0 < r["final_median_m"] < 1.5 and 0.0 < r["heldout_inside_mean_m"] < 1.5 and 0.0 <= r["success_rate"] <= 1.0
    assert r["robot_time_s"] == pytest.approx(60.0) and r["wall_s"] >= r["train_s"] > 0


@pytest.mark.parametrize("argv,msg", [(["--steps", "0"], "--steps: "), (["--algo", "dqn"], "--algo: invalid choice"),
                                      (["--envs", "2"], "--envs: SAC + HER here trains on one env")])
def test_bad_input_is_one_line_and_exit_2(argv, msg, capsys):
    with pytest.raises(SystemExit) as exc:
        rl_reach.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and msg in err[0]
