"""What `bha evaluate --out DIR` writes besides config.json: evaluation.json, errors.png and the report.

The headline compares the evaluated learner with the paper's Table III (its learner after T = 90 000
samples on the 120 targets X*) through the rows of every goal-babbling report
(bha.experiments.report_headline.learning_rows), so the same numbers carry the same labels everywhere.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bha.experiments import plots as P

# the summary keys of learning_rows for an evaluation without / with the feedback protocol
_KEYS = {False: ("final_mean_m", "final_median_m", "failure_corr"), True: ("feedback_mean_m", "feedback_median_m", "feedback_failure_corr")}


def headline_of(config: Any, result: dict[str, Any], column: str) -> dict[str, Any]:
    from bha.experiments.report_headline import learning_rows
    from bha.experiments.run_summary import headline_record, row

    values = (result["mean_m"], result["median_m"], result["failure_corr"])
    rows = learning_rows({column: {k: {"mean": v} for k, v in zip(_KEYS[config.feedback], values)}}, trials=1)
    rows += [row("max E^X", column, f"{100 * result['max_m']:.2f} cm"), row("targets", column, str(result["n"])),
             row("targets beyond the reach", column, f"{result['unreachable_targets']} (reach {result['max_reach_m']:.2f} m)")]
    if config.feedback:
        rows.append(row("diverged in feedback", column, f"{result['diverged']} of {result['n']}"))
    on = f"the targets of {config.targets}" if config.targets else "the learner's own grid"
    how = f"feedforward, then Cartesian feedback (alpha {config.alpha:g}, Sec. IV-C)" if config.feedback else "feedforward, 20 s per target (Sec. IV-A)"
    summary = f"Learner {config.learner} on the {P.PLANT_NAMES.get(config.plant, config.plant)}, {on}; {how}; seed {config.seed}."
    note = ("The paper's values and the goals are those of its learner after T = 90 000 samples on its 120 targets X*; "
            "they apply to this evaluation only for such a learner on those targets.")
    return headline_record(summary, column, rows, note)


def write_outputs(out: Path, config: Any, result: dict[str, Any], reached: Any) -> Path:
    """evaluation.json, errors.png (histogram and the 3-D targets / reached), metrics.json, report.md and report.html."""
    from bha.experiments.babble_plots import plot_histograms
    from bha.experiments.report_headline import PLANT_COLUMNS
    from bha.experiments.run_summary import finish
    from bha.io import atomic_write_json

    atomic_write_json(out / "evaluation.json", result)
    errors = np.asarray(result["errors_m"])[None, :]
    label = "with feedback" if config.feedback else "feedforward"
    title = P.run_title("Evaluation of a saved learner", config.plant, f"learner {Path(config.learner).name}", P.run_name(out))
    plot_histograms({config.plant: [(label, errors)]}, 1, title, out, "errors.png", grids={config.plant: (reached.x_star, reached.x)})
    column = PLANT_COLUMNS.get(config.plant, config.plant)
    metrics = {k: v for k, v in result.items() if k != "errors_m"}
    return finish(out, f"Evaluation of {Path(config.learner).name} on the {P.PLANT_NAMES.get(config.plant, config.plant)}",
                  headline_of(config, result, column), metrics,
                  ["## Files", "", "- `evaluation.json`: the result, with every target's error (`errors_m`)", ""])
