"""`bha nonstationary NAME`: Figs. 10a, 10b, 11 (Sec. V-B, V-C) and the Table I drift (II-C).

    bha nonstationary fig10a|fig10b|fig11 [--plant cc|twin|both (default)] [--trials K] [--samples N] [--quick]
                      [--out DIR] [--json] [--seed S] [--workers W]
    bha nonstationary table1-drift [--samples N] [--quick] [--out DIR] [--json] [--seed S]

Defaults are the paper's: T = 90 000, T_s = 45 000, evaluations every 9000, 3 trials. ``--samples N``
compresses the schedule (T_s = N/2, evaluations every N/10). ``--quick``: T = 2000 (T_s = 1000,
evaluations every 500), 1 trial; for table1-drift 1500 samples with accelerated ageing. Results:
DIR/<plant>/ (config.json, grid.json, curves.npz, metrics.json, NAME.png, report.md) and DIR/report.md
over the plants run (default DIR = results/nonstationary/NAME).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from bha_twin.io import atomic_write_json, atomic_write_text
from experiments.nonstationary import (
    EXPERIMENTS,
    Table1DriftConfig,
    combine_reports,
    finish_from_trials,
    default_grid,
    quick_config,
    report_md,
    run_experiment,
    scaled_config,
    summary,
    table1_drift,
    trials_from_log,
    write_results,
)

NAMES = (*EXPERIMENTS, "table1-drift")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=NAMES, help="experiment")
    parser.add_argument("--plant", default="both", choices=("cc", "twin", "both"), help="plant(s) to run on (fig10a/10b/11)")
    parser.add_argument("--trials", type=int, default=None, help="independent trials (default 3, quick 1)")
    parser.add_argument("--samples", type=int, default=None, help="T (default 90000; the schedule is compressed: T_s = T/2, eval every T/10)")
    parser.add_argument("--eval-every", type=int, default=None, help="evaluation interval (default 9000 / T/10 / quick 500); must divide T_s")
    parser.add_argument("--seed", type=int, default=0, help="master seed (trial seeds: experiments.parallel.trial_seeds)")
    parser.add_argument("--workers", type=int, default=None, help="parallel trial processes (default: all cores)")
    parser.add_argument("--quick", action="store_true", help="short run for tests")
    parser.add_argument("--drift-units", choices=("range", "m"), default="range",
                        help="fig10b: eq. (11)'s o, s as fractions of each bellow's range (default; the paper's 8-10 cm) or in metres")
    parser.add_argument("--out", type=Path, default=None, help="results folder (default results/nonstationary/NAME)")
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")
    parser.add_argument("--report-only", action="store_true", help="only rebuild DIR/report.md from DIR/cc and DIR/twin")
    parser.add_argument("--from-log", type=Path, default=None, help="write DIR/<plant>/ from the progress log of a run stopped early (its complete trials; same options as the run)")
    parser.add_argument("--finish", action="store_true", help="write DIR/<plant>/ results from its finished trials (interrupted run), then the report")


def _config(args: argparse.Namespace, plant: str):
    extra = {"seed": args.seed, "workers": args.workers, "drift_units": args.drift_units}
    if args.quick:
        extra["grid_samples"] = 20_000
    if args.trials is not None:
        extra["trials"] = args.trials
    if args.eval_every is not None:
        extra["eval_every"] = args.eval_every
    if args.samples is not None:
        return scaled_config(args.name, plant, args.samples, **extra)
    if args.quick:
        return quick_config(args.name, plant, **extra)
    from experiments.nonstationary import NonstationaryConfig

    return NonstationaryConfig(experiment=args.name, plant=plant, **extra)


def run(args: argparse.Namespace) -> int:
    out = args.out if args.out is not None else Path("results/nonstationary") / args.name
    if args.trials is not None and args.trials < 1:
        raise ValueError(f"--trials: need >= 1, got {args.trials}")
    if args.name == "table1-drift":
        samples = args.samples if args.samples is not None else (1500 if args.quick else 90_000)
        cfg = Table1DriftConfig(samples=samples, seed=args.seed, grid_samples=20_000 if args.quick else 100_000)
        res = table1_drift(cfg, out=out, progress=None if args.json else print)
        if args.json:
            print(json.dumps(res))
        else:
            print((out / "report.md").read_text())
        return 0
    if args.from_log is not None:
        if args.plant == "both":
            raise ValueError("--from-log: name the plant of the logged run (--plant cc or twin)")
        cfg = _config(args, args.plant)
        trials = trials_from_log(args.from_log, cfg)
        write_results(replace(cfg, trials=len(trials)), trials, default_grid(cfg), out / args.plant)
        print(combine_reports(out))
        return 0
    if args.finish:
        for plant in ("cc", "twin") if args.plant == "both" else (args.plant,):
            if (out / plant / "trials").is_dir():
                finish_from_trials(out / plant)
    if args.report_only or args.finish:
        print(combine_reports(out))
        return 0
    plants = ("cc", "twin") if args.plant == "both" else (args.plant,)
    runs, metrics = {}, {}
    grid = None
    for plant in plants:
        cfg = _config(args, plant)
        grid = grid or default_grid(cfg)
        trials, m = run_experiment(cfg, out=out / plant, grid=grid, progress=not args.json)
        runs[plant] = (cfg, trials)
        metrics[plant] = {"summary": summary(cfg, trials), "claims": m["claims"] if m else None}
    atomic_write_text(out / "report.md", report_md(args.name, runs, nested=True))
    atomic_write_json(out / "metrics.json", metrics)
    if args.json:
        print(json.dumps(metrics))
    else:
        print((out / "report.md").read_text())
        print(f"results in {out}")
    return 0
