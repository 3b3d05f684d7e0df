"""The headline of a results folder: its few numbers that matter, beside the paper's and the goals, with
met / missed; read back from the folder's own files (config.json, metrics.json or results.json), so a
finished folder's page can be rebuilt at any time (`bha report DIR`).

One reader per kind of folder (config.json's ``kind``): goal-babbling runs (`bha babble`, and
`bha reproduce sec4|main` per plant), Sec. II validations, nonstationary runs (the paper's claims),
sweeps (a row per setting); the one-shot commands (`bha evaluate`, `bha validate`, `bha render`) record
their headline in metrics.json when they write it (bha.experiments.run_summary), and it is read back.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bha.experiments.reproduce_report import PAPER_T, PAPER_TABLE3, TARGETS, count


@dataclass(frozen=True)
class Row:
    """One headline quantity: the paper's value, the goal, and a value (and met / missed / '') per column."""

    quantity: str
    paper: str
    goal: str
    values: dict[str, str]
    status: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Headline:
    title: str  # the report's own title (report.md's first heading)
    summary: str  # what ran: plants, learner, samples, trials, seeds
    columns: list[str]  # the value columns (plants, or measures of a sweep)
    rows: list[Row]
    note: str = ""  # whether the paper's values apply to this run


def _read(folder: Path, name: str) -> Any:
    path = folder / name
    return json.loads(path.read_text()) if path.is_file() else None


def title_of(folder: Path) -> str:
    """The first '# ' heading of the folder's report.md (else the folder's name)."""
    md = folder / "report.md"
    for line in (md.read_text().splitlines() if md.is_file() else []):
        if line.startswith("# "):
            return line[2:].strip()
    return folder.name


# ---- goal babbling: the Table III numbers ---------------------------------------------------------------
PLANT_COLUMNS = {"cc": "CC plant", "twin": "twin"}
# (quantity, summary key, scale, unit, the paper's value or None, the goal's metric key in TARGETS or None)
LEARNING = (
    ("mean E^X at T", "final_mean_m", 100, "cm", np.mean(PAPER_TABLE3["ff_mean_m"]), "ff_mean_m"),
    ("median E^X at T", "final_median_m", 100, "cm", np.mean(PAPER_TABLE3["ff_median_m"]), "ff_median_m"),
    ("mean E^X with feedback", "feedback_mean_m", 100, "cm", np.mean(PAPER_TABLE3["fb_mean_m"]), "fb_mean_m"),
    ("median E^X with feedback", "feedback_median_m", 100, "cm", np.mean(PAPER_TABLE3["fb_median_m"]), None),
    ("failure correlation C", "failure_corr", 1, "", np.mean(PAPER_TABLE3["ff_failure_corr"]), "ff_failure_corr"),
    ("C with feedback", "feedback_failure_corr", 1, "", np.mean(PAPER_TABLE3["fb_failure_corr"]), "fb_failure_corr"),
    ("initial mean E^X (t = 0)", "initial_mean_m", 100, "cm", 0.30, None),
    ("held-out inside X*: mean E^X", "heldout_inside_mean_m", 100, "cm", None, None),
    ("held-out outside X*: mean E^X", "heldout_outside_mean_m", 100, "cm", None, None),
)
GOALS = {key: (op, thr) for _, key, op, thr in TARGETS}


def _number(v: float | None, scale: float, unit: str) -> str:
    if v is None or not np.isfinite(v):
        return "\u2014"
    digits = 2 if unit else 3
    return f"{v * scale:.{digits}f}" + (f" {unit}" if unit else "")


def _goal(key: str | None, unit: str) -> tuple[str, Any]:
    if key is None:
        return "\u2014", None
    op, thr = GOALS[key]
    sym = {"<=": "\u2264", ">=": "\u2265", "|<=|": "|C| \u2264"}[op]
    return (f"{sym} {thr * 100:g} cm" if unit == "cm" else f"{sym} {thr:g}"), (op, thr)


def _met(value: float | None, goal: Any) -> str:
    if goal is None or value is None or not np.isfinite(value):
        return ""
    op, thr = goal
    ok = value <= thr if op == "<=" else value >= thr if op == ">=" else abs(value) <= thr
    return "met" if ok else "missed"


def learning_rows(summaries: dict[str, dict[str, Any]], trials: int) -> list[Row]:
    """The headline rows of goal-babbling runs from their summaries (bha.experiments.babble_results.summarise) per column."""
    rows = []
    for quantity, key, scale, unit, paper, goal_key in LEARNING:
        stats = {col: s.get(key) or {} for col, s in summaries.items()}
        if all(st.get("mean") is None for st in stats.values()):
            continue
        goal_text, goal = _goal(goal_key, unit)
        values, status = {}, {}
        for col, st in stats.items():
            text = _number(st.get("mean"), scale, unit)
            if trials > 1 and st.get("std") is not None:
                text += f" \u00b1 {st['std'] * scale:.{2 if unit else 3}f}"
            values[col], status[col] = text, _met(st.get("mean"), goal)
        rows.append(Row(quantity, "\u2014" if paper is None else _number(paper, scale, unit), goal_text, values, status))
    return rows


def _applies_note(samples: int, quick: bool) -> str:
    if quick:
        return (f"Quick mode: sizes for tests. The paper's values and the goals are after T = {count(PAPER_T)} samples; "
                "this run's numbers are not comparable with them.")
    if samples >= PAPER_T:
        return f"The paper's values and the goals are after T = {count(PAPER_T)} samples, as in this run."
    return (f"The paper's values and the goals are after T = {count(PAPER_T)} samples; this run has T = {count(samples)}, "
            "so they are shown but not expected to be met.")


def _learning(folder: Path, config: dict[str, Any]) -> Headline:
    from bha.experiments.babble_report import learner_name

    if config["kind"] == "babble":
        summaries = {PLANT_COLUMNS.get(config["plant"], config["plant"]): (_read(folder, "results.json") or {}).get("summary", {})}
        learner = learner_name(config.get("babbling", {}))
        seeds = f"seeds {config['seed']}..{config['seed'] + config['trials'] - 1}" if config["trials"] > 1 else f"seed {config['seed']}"
    else:
        plants = (_read(folder, "metrics.json") or {}).get("plants", {})
        summaries = {PLANT_COLUMNS.get(p, p): m["summary"] for p, m in plants.items()}
        learner = "paper's learner (LLM, Table II)"
        seeds = f"seed {config['seed']}" + (f"..{config['seed'] + config['trials'] - 1}" if config["trials"] > 1 else "")
    summary = (f"{' and '.join(summaries) or config.get('plant', '')}; {learner}; T = {count(config['samples'])} samples, "
               f"{config['trials']} trial(s), {seeds}, evaluation every {count(config['eval_every'])}.")
    return Headline(title_of(folder), summary, list(summaries), learning_rows(summaries, int(config["trials"])),
                    _applies_note(int(config["samples"]), bool(config.get("quick"))))


# ---- the other kinds ------------------------------------------------------------------------------------
def _sec2(folder: Path, config: dict[str, Any]) -> Headline:
    m = _read(folder, "metrics.json") or {}
    head, table = m.get("header", []), m.get("table", [])
    cols = head[2:]
    rows = [Row(r[0] + " [cm]", r[1], "\u2014", dict(zip(cols, r[2:]))) for r in table]
    return Headline(title_of(folder), f"{' and '.join(cols)}; no learner (the plant against Sec. II); seed {config['seed']}.", cols, rows,
                    "Quick mode: sizes for tests." if config.get("quick") else "")


def _claims(claims: list[dict[str, Any]]) -> dict[str, tuple[str, str]]:
    """{claim: (detail, 'met' / 'missed' / '' for information)}."""
    return {c["text"]: (c["detail"], "" if c["met"] is None else ("met" if c["met"] else "missed")) for c in claims}


def _nonstationary(folder: Path, config: dict[str, Any]) -> Headline:
    m = _read(folder, "metrics.json") or {}
    drift = _read(folder, "table1_drift.json")
    if drift is not None:
        rows = [Row(drift["claim"], "Table I 'after' (Sec. II-C)", "\u2014", {"twin": f"{drift['seg3_entries_over_2p5mm']} entries > 2.5 mm, "
                    f"largest {drift['max_abs_delta_m'] * 1000:.1f} mm"}, {"twin": "met" if drift["claim_met"] else "missed"})]
        return Headline(title_of(folder), "twin with creep; paper's learner (LLM, Table II).", ["twin"], rows)
    per = {m["plant"]: m["claims"]} if "claims" in m else {p: v["claims"] for p, v in m.items() if isinstance(v, dict) and "claims" in v}
    cols = [PLANT_COLUMNS.get(p, p) for p in per]
    texts = list(dict.fromkeys(c["text"] for cl in per.values() for c in cl))
    got = {PLANT_COLUMNS.get(p, p): _claims(cl) for p, cl in per.items()}
    rows = []
    for t in texts:
        status = {c: got[c].get(t, ("", ""))[1] for c in cols}
        rows.append(Row(t, "claimed (Sec. V)" if any(status.values()) else "\u2014", "\u2014",
                        {c: got[c].get(t, ("\u2014", ""))[0] for c in cols}, status))
    what = config.get("experiment") or config.get("name", "")
    return Headline(title_of(folder), f"{what} on {' and '.join(cols)}; learning on against learning off.", cols, rows)


def _sweep(folder: Path, config: dict[str, Any]) -> Headline:
    from bha.experiments.babble_plots import PAPER_FINAL_MEAN_CM

    res = _read(folder, "results.json") or {}
    cols = ["final mean E^X", "final median E^X"]
    rows = []
    for s in res.get("settings", []):
        name = ", ".join(f"{k} = {v}" for k, v in s["params"].items()) or "base"
        vals = {c: _number(s[k], 100, "cm") + (f" \u00b1 {s[k[:-2] + '_std_m'] * 100:.2f}" if s.get(k[:-2] + "_std_m") is not None else "")
                for c, k in zip(cols, ("final_mean_m", "final_median_m"))}
        rows.append(Row(name + f" ({len(s['seeds'])} seeds)", f"{PAPER_FINAL_MEAN_CM} cm (mean, T = {count(PAPER_T)})", "\u2014", vals))
    plant = config.get("plant") or ("twin" if "rates_hz" in config else "")
    return Headline(title_of(folder), f"{PLANT_COLUMNS.get(plant, plant)}; a row per setting, mean \u00b1 1 std over the seeds.", cols, rows)


def _recorded(folder: Path, config: dict[str, Any]) -> Headline:
    h = (_read(folder, "metrics.json") or {}).get("headline") or {}
    rows = [Row(r["quantity"], r["paper"], r["goal"], r["values"], r.get("status") or {}) for r in h.get("rows", [])]
    return Headline(title_of(folder), h.get("summary", f"a {config.get('kind')} run"), list(h.get("columns", [])), rows, h.get("note", ""))


def headline(folder: str | Path) -> Headline:
    """The headline of a bha results folder (ValueError when its config.json is not bha's)."""
    from bha.experiments.engine.run_folder import read_marker

    folder = Path(folder)
    config = read_marker(folder)
    if config is None:
        raise ValueError(f"{folder}: not a bha results folder (no config.json with bha's marker)")
    kind = config.get("kind")
    if kind == "babble" or (kind == "reproduce" and config.get("experiment") in ("sec4", "main")):
        return _learning(folder, config)
    if kind == "reproduce":
        return _sec2(folder, config)
    if kind in ("nonstationary", "nonstationary-experiment"):
        return _nonstationary(folder, config)
    if kind == "sweep":
        return _sweep(folder, config)
    if kind in ("evaluate", "validate", "render"):
        return _recorded(folder, config)
    return Headline(title_of(folder), f"a {kind} run", [], [])
