"""report.md of `bha reproduce` and `bha main`: the paper beside the plants that were run.

Rules: a column per plant that was run (never an empty one for a plant that was not), one unit per
table (distances in cm; failure correlations and times in tables of their own), and every paper
target says whether it applies to this run: the paper's Table III numbers are after T = 90 000
samples, so a shorter run (the main job: 20 000) is compared but not expected to meet them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bha.experiments.engine.results import markdown_table

PLANT_LABELS = {"cc": "CC plant", "twin": "twin"}
PAPER_TABLE3 = {  # Table III, per trial, after T = 90 000 samples
    "ff_mean_m": (0.0186, 0.0184, 0.0209),
    "ff_median_m": (0.0155, 0.0149, 0.0162),
    "ff_failure_corr": (0.832, 0.728, 0.845),
    "fb_mean_m": (0.0074, 0.0088, 0.0071),
    "fb_median_m": (0.0067, 0.0080, 0.0064),
    "fb_failure_corr": (-0.045, 0.101, 0.017),
}
PAPER_T = 90_000  # samples behind Table III and the Sec. IV-A final numbers
PAPER_SEC2 = {
    "D_m": 0.0047,  # Sec. II-B
    "fig3_std_cm": (4.4, 4.4, 0.6),  # Sec. II-B, Fig. 3
    "settle_max_s": 20.0,  # Sec. II-A
}
PAPER_SEC4 = {"initial_mean_m": 0.30, "angular_first_eval_m": 0.02, "angular_final_m": 0.013}  # Sec. IV-A text
# The paper targets (from Table III and Sec. IV-C): (label, metric key, comparison, threshold in m or unitless)
TARGETS: tuple[tuple[str, str, str, float], ...] = (
    ("final mean E^X", "ff_mean_m", "<=", 0.020),
    ("final median E^X", "ff_median_m", "<=", 0.015),
    ("feedback mean E^X", "fb_mean_m", "<=", 0.009),
    ("failure corr. C, feedforward", "ff_failure_corr", ">=", 0.6),
    ("failure corr. abs(C), feedback", "fb_failure_corr", "|<=|", 0.2),
)


def count(n: int) -> str:
    """90000 -> "90 000" (as the paper writes sample counts)."""
    return f"{int(n):,}".replace(",", " ")


def fmt(v: Any, scale: float = 1.0, digits: int = 2) -> str:
    """A number (or a list, joined by " / ") scaled and rounded; "—" where nothing was measured."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "—"
    if isinstance(v, (list, tuple)):
        return " / ".join(fmt(x, scale, digits) for x in v)
    return f"{float(v) * scale:.{digits}f}"


def cm(v: Any) -> str:
    return fmt(v, 100, 2)


def corr(v: Any) -> str:
    return fmt(v, 1, 3)


def header(plants: tuple[str, ...], first: str = "quantity", paper: str = "paper (robot)") -> list[str]:
    return [first, paper, *(PLANT_LABELS[p] for p in plants)]


def agg(per_trial: list[dict[str, Any]], key: str) -> float | None:
    """Mean over trials of ``key`` (trials without it are left out)."""
    v = [t[key] for t in per_trial if t.get(key) is not None and np.isfinite(t[key])]
    return float(np.mean(v)) if v else None


def run_note(config: Any) -> str:
    note = f"Run `{config.requested or config.experiment}`: plants {', '.join(config.plants)}, seed {config.seed}"
    if config.experiment != "sec2":
        note += f", {config.trials} trial(s) x {config.samples} samples, evaluation every {config.eval_every}"
    if config.quick:
        note += ". **Quick mode**: sizes for tests, the numbers are not comparable with the paper"
    return note + "."


def video_lines(videos: dict[str, Any] | None) -> list[str]:
    if not videos:
        return []
    if "skipped" in videos:
        return ["## Videos", "", f"Skipped: {videos['skipped']}", ""]
    lines = ["## Videos", "", f"Rendered offscreen ({videos.get('gl_backend')}):", ""]
    for kind, info in videos.items():
        if isinstance(info, dict) and "video" in info:
            rel = Path(info["video"]).name
            extra = f", grid mean {info['mean_m'] * 100:.2f} cm" if "mean_m" in info else ""
            lines.append(f"- [{rel}]({rel}) — {kind}, {info['frames']} frames{extra}")
    return lines + [""]


def section(title: str, *blocks: str) -> list[str]:
    """Markdown lines of a ``## title`` section with its blocks (tables, paragraphs), blank-line separated."""
    lines = [f"## {title}", ""]
    for b in blocks:
        lines += [b, ""]
    return lines


def _figures(run_path: Path) -> list[str]:
    lines = []
    for png in sorted(Path(run_path).rglob("*.png")):
        rel = png.relative_to(run_path)
        lines += [f"![{rel.stem}]({rel.as_posix()})", ""]
    return lines


# ---- Sec. II -------------------------------------------------------------------------------------------
def report_sec2(config: Any, m: dict[str, Any], run_path: Path) -> tuple[str, list[str], list[list[str]]]:
    """(report text, header, rows of the cm table)."""
    plants = tuple(config.plants)

    def get(plant: str, name: str, key: str) -> Any:
        r = (m.get(plant) or {}).get(name)
        return None if r is None else r.get(key)

    def cells(per_plant: dict[str, str]) -> list[str]:
        return [per_plant[p] for p in plants]

    rows = [
        ["Fig. 3 std x1 / x2 / x3", fmt(PAPER_SEC2["fig3_std_cm"]), *cells({p: fmt(get(p, "fig3", "std_cm")) for p in plants})],
        ["repeatability D", cm(PAPER_SEC2["D_m"]), *cells({"cc": "0 (deterministic)", "twin": cm(get("twin", "repeatability", "D_m"))})],
    ]
    t1 = (m.get("twin") or {}).get("table1")
    if t1:
        for row, paper, twin in zip(t1["paper_seg3_rows"], t1["paper_seg3_length_m"], t1["twin_seg3_length_m"]):
            p = " ".join("1.2" if c == "1" else "0" for c in row)
            rows.append([f"Table I seg. 3, p = ({p}) bar: lengths", cm(paper), *cells({"cc": "— (ranges from twin)", "twin": cm(twin)})])
        rows.append(["Table I seg. 3, largest abs(twin - paper)", "—", *cells({"cc": "—", "twin": fmt(t1["max_error_mm"], 0.1, 3)})])
    times = [["time to equilibrium, max", "up to ~20", *cells({"cc": "0 (instant)", "twin": fmt(get("twin", "settling", "max_s"), 1, 1)})]]
    lines = [
        f"# Sec. II ({config.requested or config.experiment}): " + " and ".join(PLANT_LABELS[p] for p in plants),
        "",
        run_note(config),
        "",
        *section("Positions and lengths [cm]", markdown_table(header(plants), rows)),
        *section("Time [s]", markdown_table(header(plants), times)),
    ]
    if "cc" in plants:
        lines += ["CC plant: the constant-curvature model is instant and noise-free, so repeatability and settling are trivial there; "
                  "its actuation ranges (Table I) are measured on the twin (docs/DESIGN.md), so Table I is a twin-only comparison.", ""]
    lines += ["## Figures", "", *_figures(run_path), *video_lines(m.get("videos"))]
    return "\n".join(lines) + "\n", header(plants), rows


# ---- Sec. IV -------------------------------------------------------------------------------------------
def _met(value: float | None, op: str, thr: float) -> str:
    if value is None:
        return "not measured"
    ok = value <= thr if op == "<=" else value >= thr if op == ">=" else abs(value) <= thr
    return "met" if ok else "missed"


def targets_table(config: Any, metrics: dict[str, Any]) -> list[dict[str, Any]]:
    """The paper targets on every plant run (mean over trials), met / missed, and whether they apply:
    the paper's numbers are after T = 90 000 samples, so they are expected only with that budget."""
    applies = int(config.samples) >= PAPER_T and not config.quick
    out = []
    for label, key, op, thr in TARGETS:
        values = {p: agg(metrics["plants"][p]["table3"], key) for p in config.plants if p in metrics["plants"]}
        out.append({
            "target": label, "key": key, "op": op.strip("|"), "threshold": thr, "unit": "m" if key.endswith("_m") else "",
            "paper_samples": PAPER_T, "applies": applies,
            "values": values, "status": {p: _met(v, op, thr) for p, v in values.items()},
        })
    return out


def _targets_md(config: Any, targets: list[dict[str, Any]], distances: bool) -> str:
    plants = tuple(config.plants)
    applies = f"yes (T = {count(config.samples)})" if targets and targets[0]["applies"] else f"no: this run has T = {count(config.samples)}"
    rows = []
    for t in targets:
        if (t["unit"] == "m") != distances:
            continue
        thr = f"{t['op']} {t['threshold'] * 100:g}" if distances else f"{t['op']} {t['threshold']:g}"
        conv = cm if distances else corr
        rows.append([t["target"], thr, applies, *(f"{conv(t['values'].get(p))} **{t['status'].get(p, 'not measured')}**" for p in plants)])
    return markdown_table(["target", "threshold", f"applies (paper: T = {count(PAPER_T)})", *(PLANT_LABELS[p] for p in plants)], rows)


def report_sec4(config: Any, m: dict[str, Any], run_path: Path) -> tuple[str, list[str], list[list[str]]]:
    """(report text, header, rows of the cm table)."""
    plants = tuple(p for p in config.plants if p in m["plants"])
    pm = m["plants"]
    P = PAPER_TABLE3

    def per_plant(get) -> list[str]:  # noqa: ANN001 - plant -> cell
        return [get(p) for p in plants]

    def summary(p: str, key: str) -> Any:
        return (pm[p]["summary"].get(key) or {}).get("mean")

    dist = [
        ["final mean E^X", cm(np.mean(P["ff_mean_m"])), *per_plant(lambda p: cm(agg(pm[p]["table3"], "ff_mean_m")))],
        ["final median E^X", cm(np.mean(P["ff_median_m"])), *per_plant(lambda p: cm(agg(pm[p]["table3"], "ff_median_m")))],
        ["feedback: mean E^X", cm(np.mean(P["fb_mean_m"])), *per_plant(lambda p: cm(agg(pm[p]["table3"], "fb_mean_m")))],
        ["feedback: median E^X", cm(np.mean(P["fb_median_m"])), *per_plant(lambda p: cm(agg(pm[p]["table3"], "fb_median_m")))],
        ["initial mean E^X (t = 0)", cm(PAPER_SEC4["initial_mean_m"]), *per_plant(lambda p: cm(summary(p, "initial_mean_m")))],
        ["angular part after 1st evaluation", cm(PAPER_SEC4["angular_first_eval_m"]), *per_plant(lambda p: cm(summary(p, "angular_first_eval_m")))],
        ["angular part, final", cm(PAPER_SEC4["angular_final_m"]), *per_plant(lambda p: cm(summary(p, "angular_final_m")))],
        ["radial part, final", "—", *per_plant(lambda p: cm(summary(p, "radial_final_m")))],
    ]
    for fb, label in (("", "feedforward"), ("feedback_", "feedback")):  # the targets file's held-out sets (bha.learning.targets)
        for h in ("inside", "outside"):
            for k in ("mean", "median", "max"):
                dist.append([f"held-out {h} X*, {label}: {k} E^X", "—", *per_plant(lambda p, key=f"{fb}heldout_{h}_{k}_m": cm(summary(p, key)))])
    corrs = [
        ["failure correlation C, feedforward", corr(np.mean(P["ff_failure_corr"])), *per_plant(lambda p: corr(agg(pm[p]["table3"], "ff_failure_corr")))],
        ["failure correlation C, feedback", corr(np.mean(P["fb_failure_corr"])), *per_plant(lambda p: corr(agg(pm[p]["table3"], "fb_failure_corr")))],
    ]
    for a in config.feedback_alphas:
        dist.append([f"feedback alpha = {a:g} (paper 0.02): mean E^X", "—", *per_plant(lambda p: cm(summary(p, f"feedback_alpha_{a:g}_mean_m")))])
        corrs.append([f"feedback alpha = {a:g} (paper 0.02): C", "—", *per_plant(lambda p: corr(summary(p, f"feedback_alpha_{a:g}_failure_corr")))])

    def per_trial(keys: tuple[str, ...], conv) -> list[list[str]]:  # noqa: ANN001
        rows = [[f"paper, trial {i + 1}", *(conv(P[k][i]) for k in keys)] for i in range(3)]
        for p in plants:
            rows += [[f"{PLANT_LABELS[p]}, trial {i + 1} (seed {t['seed']})", *(conv(t[k]) for k in keys)] for i, t in enumerate(pm[p]["table3"])]
        return rows

    tg = m["targets"]
    main = config.experiment == "main"
    lines = [
        "# Main job: goal babbling on the twin, evaluation, feedback, videos" if main
        else f"# Sec. IV ({config.requested or config.experiment}): " + " and ".join(PLANT_LABELS[p] for p in plants),
        "",
        run_note(config),
        "",
        f"Final numbers after T = {count(config.samples)} samples, mean over {config.trials} trial(s); paper: mean over its 3 trials "
        f"after T = {count(PAPER_T)} (Table III, Sec. IV-A); evaluation hold {config.settle_s:g} s per target; feedback: Sec. IV-C protocol "
        f"({config.feedforward_s:g} s feedforward, {config.feedback_s:g} s loop at 5 Hz, alpha = 0.02; paper 5 s + 15 s).",
        "",
        *section("Errors [cm]", markdown_table(header(plants), dist)),
        *section("Failure correlation C (eq. 10, no unit)", markdown_table(header(plants), corrs)),
        "## Paper targets",
        "",
        f"The targets are the paper's values after T = {count(PAPER_T)} samples; "
        + (f"this run has T = {count(config.samples)}, so they are compared but not expected to be met." if not tg or not tg[0]["applies"]
           else "this run has the same budget, so they apply."),
        "",
        "Errors [cm]:",
        "",
        _targets_md(config, tg, distances=True),
        "",
        "Failure correlation C:",
        "",
        _targets_md(config, tg, distances=False),
        "",
        "## Table III per trial",
        "",
        "Errors [cm]:",
        "",
        markdown_table(["trial", "ff mean", "ff median", "fb mean", "fb median"], per_trial(("ff_mean_m", "ff_median_m", "fb_mean_m", "fb_median_m"), cm)),
        "",
        "Failure correlation C:",
        "",
        markdown_table(["trial", "ff C", "fb C"], per_trial(("ff_failure_corr", "fb_failure_corr"), corr)),
        "",
        "## Figures",
        "",
        "Fig. 5 (a-c): error curves over samples, every trial.",
        "",
        "![fig5](fig5_curves.png)",
        "",
        "Fig. 6: effector samples x_t recorded during babbling (every 10th), first trial.",
        "",
        "![fig6](fig6_samples.png)",
        "",
        "Fig. 7: error histograms at t = 0, the evaluation nearest 9 000 and the end (first trial); 3-D: targets (red) vs "
        "reached points (blue) of the final learner, re-evaluated on a fresh plant.",
        "",
        "![fig7](fig7_histograms.png)",
        "",
        "Fig. 9: with Cartesian feedback (histogram from the trial; 3-D from the re-evaluation).",
        "",
        "![fig9](fig9_feedback.png)",
        "",
        *video_lines(m.get("videos")),
        "## Wall time [s]",
        "",
        markdown_table(["plant", "trials", "wall"], [[PLANT_LABELS[p], len(pm[p]["table3"]), f"{pm[p]['wall_s']:.1f}"] for p in plants]),
        "",
    ]
    return "\n".join(lines) + "\n", header(plants), dist


def print_summary(s: dict[str, Any]) -> None:
    """The run's cm table and targets on stdout, then the report's path."""
    print(f"\n{s['requested'] or s['experiment']}: {s['wall_s']:.1f} s")
    rows = [s["header"], *s["table"]]
    w = [max(len(str(r[i])) for r in rows) for i in range(len(s["header"]))]
    for k, r in enumerate(rows):
        print(f"{r[0]:<{w[0]}}  " + "  ".join(f"{r[i]:>{w[i]}}" for i in range(1, len(r))) + ("   [cm]" if k == 0 else ""))
    for t in s.get("targets") or []:
        scale, unit = (100, " cm") if t["unit"] == "m" else (1, "")
        got = ", ".join(f"{PLANT_LABELS[p]} {fmt(v, scale, 2 if unit else 3)}{unit} -> {t['status'][p]}" for p, v in t["values"].items())
        note = "" if t["applies"] else f" (paper value at T = {count(t['paper_samples'])}; not expected here)"
        print(f"target {t['target']} {t['op']} {t['threshold'] * scale:g}{unit}: {got}{note}")
    print(f"report: {s['report']}")
