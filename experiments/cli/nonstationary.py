"""`bha nonstationary NAME`: Figs. 10a, 10b, 11 (Sec. V-B, V-C) and the Table I drift (II-C).

    bha nonstationary fig10a|fig10b|fig11 [--plant cc|twin|both (default)] [--trials K] [--seeds N] [--samples N] [--quick]
                      [--out DIR] [--json] [--seed S] [--workers W] [--targets FILE.json] [--drift-units cm|range|m]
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

from bha.experiments import nonstationary_run as ns
from bha.experiments.cli import checks as c
from bha.experiments.cli.babble import add_targets_option
from bha.experiments.engine.run_folder import read_marker, run_lock
from bha.experiments.nonstationary import NonstationaryConfig, default_grid
from bha.twin.nonstationary import DRIFT_UNITS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=ns.NAMES, help="experiment")
    parser.add_argument("--plant", default="both", choices=("cc", "twin", "both"), help="plant(s) to run on (fig10a/10b/11)")
    parser.add_argument("--trials", type=c.run_count, default=None, help="independent trials (default 3, quick 1)")
    parser.add_argument("--samples", type=c.positive_int, default=None, help="T (default 90000; the schedule is compressed: T_s = T/2, eval every T/10)")
    parser.add_argument("--eval-every", type=c.positive_int, default=None, help="evaluation interval (default 9000 / T/10 / quick 500); must divide T_s")
    parser.add_argument("--seed", type=c.seed, default=0, help="master seed (trial seeds: bha.experiments.engine.parallel.trial_seeds)")
    parser.add_argument("--seeds", type=c.run_count, default=1,
                        help="fig10a/10b/11: master seeds SEED .. SEED+N-1, each with --trials trials; the summary pools all N x trials")
    parser.add_argument("--workers", type=c.positive_int, default=None, help="parallel trial processes (default: all cores)")
    parser.add_argument("--quick", action="store_true", help="short run for tests")
    add_targets_option(parser)
    parser.add_argument("--drift-units", choices=DRIFT_UNITS, default=NonstationaryConfig().drift_units,
                        help="fig10b: the units of eq. (11)'s q and o: cm (s a 5 %% gain error on the whole length, o 0.5 mm), "
                        "range (o, s as fractions of each bellow's range) or m (o 5 cm; the literal reading, ~3x the paper's error)")
    parser.add_argument("--out", type=c.output_dir, default=None, help="results folder (default results/nonstationary/NAME)")
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON (and no progress)")
    parser.add_argument("--report-only", action="store_true", help="only rebuild DIR/report.md from DIR/cc and DIR/twin")
    parser.add_argument("--from-log", type=c.input_file, default=None,
                        help="write DIR/<plant>/ from the progress log of a run stopped early (its complete trials; same options as the run; default: off)")
    parser.add_argument("--finish", action="store_true", help="write DIR/<plant>/ results from its finished trials (interrupted run), then the report")
    c.add_run_folder_options(parser, resume=None)
    c.add_twin_params_option(parser)


def _out(args: argparse.Namespace) -> Path:
    return args.out if args.out is not None else Path("results/nonstationary") / args.name


def _plants(args: argparse.Namespace) -> tuple[str, ...]:
    return ("cc", "twin") if args.plant == "both" else (args.plant,)


def run_from_args(args: argparse.Namespace) -> ns.NonstationaryRun:
    return ns.run_preset(args.name, _out(args), _plants(args), quick=args.quick, samples=args.samples, seed=args.seed,
                         seeds=args.seeds, trials=args.trials, eval_every=args.eval_every, workers=args.workers, drift_units=args.drift_units,
                         targets=str(args.targets or ""), twin_params=str(args.twin_params or ""))


def check(args: argparse.Namespace) -> None:
    """Configurations, the ranges and the results folder, before anything runs."""
    out = c.check_output_dir(_out(args))
    c.check_twin_params_plant(args)
    if args.twin_params is not None and args.name == "table1-drift":
        raise ValueError("--twin-params: not for table1-drift (it ages the shipped twin); fig10a, fig10b, fig11 take it")
    c.check_ranges()
    run_from_args(args)
    modes = [flag for flag, on in (("--report-only", args.report_only), ("--finish", args.finish), ("--from-log", args.from_log)) if on]
    if len(modes) > 1:
        raise ValueError(f"{', '.join(modes)}: choose one")
    if args.seeds > 1 and args.name == "table1-drift":
        raise ValueError("--seeds: not for table1-drift (a single run without trials)")
    if modes and args.name == "table1-drift":
        raise ValueError(f"{modes[0]}: not for table1-drift (a single run without trials)")
    if args.from_log is not None and args.plant == "both":
        raise ValueError("--from-log: name the plant of the logged run (--plant cc or twin)")
    if args.report_only or args.finish:
        if not any((out / p).is_dir() for p in ("cc", "twin")):
            raise ValueError(f"{modes[0]}: nothing to report in {out} (no cc/ or twin/ results of an earlier run)")
    if modes:  # they write into an earlier run's folder: it must be bha's, and finished results stay unless --overwrite
        if read_marker(out) is None and not any(read_marker(out / p) for p in ("cc", "twin")):
            raise ValueError(f"{modes[0]}: {out} is not the folder of a bha nonstationary run (no config.json with bha's marker)")
        if args.from_log is not None or args.finish:
            for plant in _plants(args):
                done = out / plant / "metrics.json"
                if done.is_file() and not args.overwrite:
                    raise ValueError(f"{modes[0]}: {out / plant} already holds finished results ({done.name}); pass --overwrite to replace them")
    else:
        c.check_run_folder(out, "--out", resume=False, overwrite=args.overwrite)


def run(args: argparse.Namespace) -> int:
    from bha.experiments.engine.progress import RunProgress

    out = _out(args)
    if args.from_log is not None or args.finish or args.report_only:
        with run_lock(out):
            return _from_earlier_run(args, out)
    spec = run_from_args(args)
    with c.replacing_if(args.overwrite, out), RunProgress(spec.stages(), enabled=not args.json) as progress:
        result = ns.run_named(spec, progress)
    if args.json:
        print(json.dumps(result))
    else:
        print((out / "report.md").read_text())
        print(f"results in {out}")
    return 0


def _from_earlier_run(args: argparse.Namespace, out: Path) -> int:
    """--from-log, --finish, --report-only: results and the report from an earlier run's folder."""
    from bha.experiments import nonstationary_report as report

    if args.from_log is not None:
        (cfg,) = run_from_args(args).configs  # --from-log names one plant
        trials = report.trials_from_log(args.from_log, cfg)
        report.write_results(replace(cfg, trials=len(trials)), trials, default_grid(cfg), out / args.plant)
        print(report.combine_reports(out))
        return 0
    if args.finish:
        for plant in _plants(args):
            if (out / plant / "trials").is_dir():
                report.finish_from_trials(out / plant)
    print(report.combine_reports(out))
    return 0
