"""studies.rl_comparison: the table's success rates are counted from the per-target errors of the runs."""

from __future__ import annotations

import json

import numpy as np


def test_rows_count_success_from_per_target_errors(tmp_path):
    from bha.experiments.cli.main import main
    from studies.rl_comparison import babble_rows, rl_row, table

    out = tmp_path / "gb"
    assert main(["babble", "--plant", "cc", "--quick", "--samples", "300", "--eval-every", "300", "--trials", "2",
                 "--heldout", "20", "--workers", "1", "--out", str(out)]) == 0
    ff, fb = babble_rows("paper", out)
    trials = json.loads((out / "results.json").read_text())["trials"]
    final = [np.load(out / f"trial_{k}_seed{t['seed']}_result.npz")["errors"][-1] for k, t in enumerate(trials)]
    assert ff["samples"] == fb["samples"] == 300 and ff["mean_m"]["n"] == 2
    assert np.isclose(ff["success_rate"]["mean"], np.mean([np.mean(e < 0.01) for e in final]))
    assert np.isclose(ff["mean_m"]["mean"], np.mean([e.mean() for e in final]))
    assert np.isclose(fb["mean_m"]["mean"], np.mean([t["feedback"]["mean_m"] for t in trials]))

    rl = tmp_path / "sac.json"
    rl.write_text(json.dumps({"algo": "sac-her", "steps": 9000, "final_mean_m": 0.0418, "success_rate": 0.067,
                              "heldout_inside_mean_m": 0.0373, "wall_s": 1.0}))
    text = table([ff, fb, rl_row(rl)])
    assert "| 9000 (0.5 h) | SAC + HER | 1 | 4.18 cm | 7 % | 3.73 cm |" in text
    assert "| 300 (0.0 h) | paper + feedback | 2 |" in text


def test_a_damaged_run_is_named_in_one_line_exit_2(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / "config.json").write_text(json.dumps({"samples": 9000}))
    (tmp_path / "results.json").write_text(json.dumps({"trials": [{"learner": "trial_0_seed0.npz"}]}))  # no result npz
    (tmp_path / "rl.json").write_text("[1")
    root = Path(__file__).resolve().parents[1]
    for argv, culprit in ((["--babble", f"a={tmp_path}"], f"--babble: {tmp_path}"), (["--rl", str(tmp_path / "rl.json")], "--rl: ")):
        r = subprocess.run([sys.executable, "-m", "studies.rl_comparison", *argv], cwd=root, capture_output=True, text=True, timeout=60)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and culprit in lines[0] and "Traceback" not in r.stderr, r.stderr
