"""`bha babble` and `bha evaluate` (issue #4 item 8): JSON schema and saved learners."""

import json
from pathlib import Path

import numpy as np
import pytest

from bha.experiments.cli import main


def test_babble_quick_json_schema_and_evaluate_saved_learner(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["babble", "--plant", "cc", "--quick", "--samples", "1200", "--eval-every", "600", "--heldout", "20",
               "--seed", "7", "--out", str(out), "--json", "--alpha", "0.02", "0.1"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    (trial,) = doc["trials"]
    for key in ("seed", "samples", "mean_m", "median_m", "max_m", "angular_m", "radial_m", "feedback", "failure_corr", "heldout_mean_m"):
        assert key in trial
    assert trial["seed"] == 7 and trial["samples"] == [0, 600, 1200]
    assert all(len(trial[k]) == 3 for k in ("mean_m", "median_m", "max_m", "angular_m", "radial_m"))
    assert set(trial["feedback"]) >= {"mean_m", "median_m", "max_m", "failure_corr"}
    assert "0.1" in trial["feedback_by_alpha"]
    assert trial["mean_m"][-1] < trial["mean_m"][0]
    learner = out / "trial_0_seed7.npz"
    assert learner.is_file() and (out / "grid.json").is_file() and (out / "curves.png").is_file()

    targets = tmp_path / "targets.npy"
    np.save(targets, np.array([[0.05, 0.0, 0.83], [0.0, -0.1, 0.82], [0.0, 0.0, 0.85]]))
    assert main(["evaluate", str(learner), "--plant", "cc", "--targets", str(targets), "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert set(ev) >= {"mean_m", "median_m", "max_m", "errors_m"} and len(ev["errors_m"]) == 3
    assert main(["evaluate", str(learner), "--plant", "cc", "--targets", str(targets), "--json", "--feedback", "--alpha", "0.1"]) == 0
    fb = json.loads(capsys.readouterr().out)
    assert fb["mean_m"] <= ev["mean_m"] + 1e-9


def test_evaluate_bad_targets_file_is_a_user_error(tmp_path, capsys):
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((4, 2)))
    learner = tmp_path / "missing.npz"
    assert main(["evaluate", str(learner), "--plant", "cc", "--targets", str(bad), "--json"]) == 2
    assert "targets" in capsys.readouterr().err


def test_eval_at_adds_an_evaluation_and_leaves_the_cc_curve_unchanged(tmp_path, capsys):
    """--eval-at 900 evaluates at 900 too; on the stateless CC plant the re-settling after it changes
    nothing, so the other evaluations are the same numbers."""
    docs = []
    for extra, name in (([], "a"), (["--eval-at", "900"], "b")):
        assert main(["babble", "--plant", "cc", "--quick", "--samples", "1200", "--eval-every", "600", "--heldout", "5", "--no-feedback",
                     "--workers", "1", "--out", str(tmp_path / name), "--json", *extra]) == 0
        docs.append(json.loads(capsys.readouterr().out)["trials"][0])
    a, b = docs
    assert a["samples"] == [0, 600, 1200] and b["samples"] == [0, 600, 900, 1200]
    assert [b["mean_m"][b["samples"].index(t)] for t in a["samples"]] == a["mean_m"]


def test_babble_report_carries_its_comparison_row_and_compare_aggregates_runs(tmp_path, capsys):
    from bha.experiments.babble_report import learner_label, row
    from bha.experiments.compare import run_curves
    from studies.compare import by_pinned, main as compare_main

    for name, extra in (("paper", []), ("alt", ["--set", "babbling.rate_half_life=600", "--set", "babbling.radius=0.08", "--average", "0.5"])):
        assert main(["babble", "--plant", "cc", "--quick", "--samples", "600", "--eval-every", "300", "--heldout", "5",
                     "--workers", "1", "--out", str(tmp_path / name), "--json", *extra]) == 0
    capsys.readouterr()
    alt = row(tmp_path / "alt")
    assert alt[1] == "llm, d 0.08, eta half-life 600, average 0.5" and learner_label({}) == "llm"
    assert "| " + " | ".join(alt) + " |" in (tmp_path / "alt" / "report.md").read_text()
    assert compare_main([str(tmp_path / "paper"), str(tmp_path / "alt"), "--out", str(tmp_path / "cmp.md"),
                         "--plot", str(tmp_path / "cmp.png")]) == 0
    assert (tmp_path / "cmp.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (c,) = run_curves(tmp_path / "alt")
    s, m, sd = c.samples, c.mean, c.std
    results = json.loads((tmp_path / "alt" / "results.json").read_text())["trials"][0]
    assert list(s) == results["samples"] and list(m) == results["mean_m"] and not sd.any()  # one trial: no spread
    text = (tmp_path / "cmp.md").read_text()
    assert text.count("(1 seeds)") == 2 and "held-out outside" in text and "outside + fb" in text
    # where the final error sits: the groups cover every target, and their weighted mean is the run's final mean
    groups = by_pinned(tmp_path / "alt")
    last = np.load(tmp_path / "alt" / f"{Path(results['learner']).stem}_curves.npz")["errors"][-1]
    assert sum(n for n, _ in groups.values()) == len(last) == 120
    total = sum(n * m for n, m in groups.values()) / sum(n for n, _ in groups.values())
    assert total == pytest.approx(results["mean_m"][-1], rel=1e-9)
    assert set(groups) <= {0, 1, 2, 3}
    assert compare_main([str(tmp_path / "alt"), "--by-pinned"]) == 0
    assert "0 pinned: targets, mean" in capsys.readouterr().out
    (tmp_path / "alt" / f"{Path(results['learner']).stem}_curves.npz").unlink()
    with pytest.raises(SystemExit) as exc:
        compare_main([str(tmp_path / "alt"), "--by-pinned"])
    assert exc.value.code == 2 and "--by-pinned: " in capsys.readouterr().err
