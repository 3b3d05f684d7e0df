"""`bha sweep NAME=V1,V2,... | delays`: a grid of babble trials over config fields x seeds
(bha.experiments.sweep), or the delays preset (bha.experiments.delay_sweep)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bha.experiments.babble import TrialConfig, plant_factory_for
from bha.experiments.cli import checks as c
from bha.experiments.delay_sweep import DelaySweepConfig, run_delay_sweep, sweep_table
from bha.experiments.sweep import SweepConfig, run_sweep

PRESETS = ("delays",)
DELAY_ONLY = ("quick", "rates", "valve_slowdown", "trials")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from bha.experiments.engine.backends import BACKENDS

    d = DelaySweepConfig()
    parser.add_argument("spec", nargs="+", metavar="NAME=V1,V2,...",
                        help="parameters to sweep (trial.*, babbling.*, feedback.*, twin.*: experiments/sweep_params.py; several give "
                        "the product), or the preset 'delays' (sample rate x valve speed on the twin)")
    parser.add_argument("--plant", choices=("cc", "twin"), default="cc", help="plant (the delays preset always runs on the twin)")
    parser.add_argument("--seeds", type=c.run_count, default=None, help="seeds per setting: --seed .. --seed + N - 1 (default 1)")
    parser.add_argument("--seed", type=c.seed, default=None, help="first seed (default 0)")
    parser.add_argument("--samples", type=c.positive_int, default=None, help=f"samples per run (default 90000; delays {d.samples})")
    parser.add_argument("--eval-every", type=c.positive_int, default=None, help=f"evaluation interval (default 9000; delays {d.eval_every})")
    parser.add_argument("--backend", choices=BACKENDS, default="processes",
                        help="processes (default: local worker processes) or ray (pip install '.[ray]'; a local runtime, or a cluster by --address)")
    parser.add_argument("--address", default=None, help="ray: address of a running cluster (default: $RAY_ADDRESS, else a local runtime)")
    parser.add_argument("--ray-runtime-env", action="store_true",
                        help="ray: ship bha's code to the cluster's nodes with the tasks (a runtime_env of the installed package; "
                        "the nodes need Python and bha's dependencies, not bha; default: off, every node has bha installed)")
    parser.add_argument("--workers", type=c.positive_int, default=None, help="parallel runs (default: number of cores; ray: CPUs of the local runtime)")
    parser.add_argument("--out", type=c.output_dir, default=None, help="results folder (default results/sweep, delays results/sweep_delays)")
    parser.add_argument("--json", action="store_true", help="print the runs as JSON (delays: the per-setting summaries)")
    c.add_run_folder_options(parser, resume="continue an interrupted sweep in --out (same options): finished runs are loaded")
    c.add_twin_params_option(parser)
    g = parser.add_argument_group("delays preset")
    g.add_argument("--quick", action="store_true", help="tiny sweep for tests (2 rates x 2 valve speeds, 60 samples)")
    g.add_argument("--rates", type=c.positive_float, nargs="+", default=None, help=f"sample rates [Hz] (default {' '.join(f'{v:g}' for v in d.rates_hz)})")
    g.add_argument("--valve-slowdown", type=c.positive_float, nargs="+", default=None,
                   help=f"valve slowdown factors: conductance / k, chambers k x slower (default {' '.join(f'{v:g}' for v in d.valve_slowdowns)}; 1 = the twin)")
    g.add_argument("--trials", type=c.run_count, default=None, help=f"trials per setting (default {d.trials}; same as --seeds)")


def _preset(args: argparse.Namespace) -> bool:
    return args.spec[0] in PRESETS


def _out(args: argparse.Namespace) -> Path:
    return args.out if args.out is not None else Path("results/sweep_delays" if _preset(args) else "results/sweep")


def _config(args: argparse.Namespace) -> SweepConfig:
    from bha.experiments.sweep_params import parse_axis

    for opt in DELAY_ONLY:
        if getattr(args, opt) not in (None, False):
            raise ValueError(f"--{opt.replace('_', '-')}: only for the delays preset")
    axes = tuple(parse_axis(s) for s in args.spec)
    samples = args.samples or TrialConfig().samples
    c.check_twin_params_plant(args)
    trial = TrialConfig(feedback=False, heldout=0, trials=1, samples=samples, eval_every=args.eval_every or min(TrialConfig().eval_every, samples))
    return SweepConfig(axes=axes, plant=args.plant, seeds=args.seeds or 1, seed=args.seed or 0, trial=trial, twin_params=str(args.twin_params or ""))


def _delay_config(args: argparse.Namespace) -> DelaySweepConfig:
    if args.seeds is not None and args.trials is not None:
        raise ValueError("--seeds, --trials: the same thing for the delays preset; give one")
    if len(args.spec) > 1:
        raise ValueError(f"{args.spec[0]}: a preset takes no NAME=VALUES ({' '.join(args.spec[1:])})")
    if args.twin_params is not None:  # the preset rescales the shipped valves; a fitted twin is not what it measures
        raise ValueError("--twin-params: not for the delays preset")
    overrides = {
        "rates_hz": tuple(args.rates) if args.rates else None,
        "valve_slowdowns": tuple(args.valve_slowdown) if args.valve_slowdown else None,
        "samples": args.samples,
        "eval_every": args.eval_every,
        "trials": args.trials or args.seeds,
        "seed": args.seed,
    }
    return (DelaySweepConfig.quick if args.quick else DelaySweepConfig.paper)(**{k: v for k, v in overrides.items() if v is not None})


def check(args: argparse.Namespace) -> None:
    """The grid (names, values, each setting's config and plant), the backend, the ranges and the run folder."""
    from bha.experiments.engine.backends import check_backend
    from bha.experiments.sweep_runs import check_plants

    from bha.experiments.engine.backends import check_cluster

    check_backend(args.backend, args.address)
    for flag, on in (("--address", args.address), ("--ray-runtime-env", args.ray_runtime_env)):
        if on and args.backend != "ray":
            raise ValueError(f"{flag}: only with --backend ray")
    if _preset(args):
        config = _delay_config(args)
        for rate in config.rates_hz:  # every rate must suit the twin's controller period
            try:
                plant_factory_for(config.trial_config(rate))(config.seed)
            except ValueError as exc:
                raise ValueError(f"--rates: the twin cannot sample at {rate:g} Hz ({exc})") from None
        from bha.experiments.delay_sweep import preset_runs

        names = {r.name for r in preset_runs(config)}
    else:
        runs = _config(args).runs()
        check_plants(runs)
        names = {r.name for r in runs}
    c.check_ranges()
    c.check_run_folder(_out(args), "--out", args.resume, args.overwrite)
    if args.resume and not _preset(args):  # the inputs' content (run_sweep checks it again, under the lock)
        from bha.experiments.babble import run_inputs
        from bha.experiments.engine.results import to_jsonable
        from bha.experiments.engine.run_folder import check_resume

        check_resume(_out(args), to_jsonable(_config(args)), run_inputs(runs[0].trial))
    if args.backend == "ray":
        check_cluster(args.address)  # an unreachable cluster: one line naming its address, before any work
    for name in sorted(names):  # each setting's folder: a plain name that fits below --out
        try:
            if "/" in name or name in (".", ".."):
                raise ValueError("not a plain folder name")
            c.check_path_room(_out(args) / name)
        except ValueError as exc:
            raise ValueError(f"{c.short(name)}: the folder of this setting cannot be written ({exc})") from None


def run(args: argparse.Namespace) -> int:
    import tempfile

    from bha.experiments.engine.backends import package_runtime_env

    out = _out(args)
    with tempfile.TemporaryDirectory(prefix="bha-ray-env-") as tmp:
        env = package_runtime_env(tmp) if args.ray_runtime_env else None
        backend = {"backend": args.backend, "workers": args.workers, "address": args.address, "runtime_env": env}
        return _run(args, out, backend)


def _run(args: argparse.Namespace, out: Path, backend: dict) -> int:
    from bha.experiments.engine.results import to_jsonable
    from bha.experiments.sweep_runs import ROW_KEYS

    if _preset(args):
        with c.replacing_if(args.overwrite, out):
            rows = run_delay_sweep(_delay_config(args), out=out, resume=bool(args.resume), bar=not args.json, **backend)
        if args.json:
            print(json.dumps({"settings": rows, "out": str(out)}))
        else:
            print(sweep_table([r for r in rows if "samples" in r]))
            print(f"results in {out}")
        return _failed([e for r in rows for e in r.get("errors", ())], len(rows) * _delay_config(args).trials, out)
    config = _config(args)
    names = [n for n, _ in config.axes]
    with c.replacing_if(args.overwrite, out):
        rows = run_sweep(config.runs(), to_jsonable(config), names, out=out, resume=bool(args.resume), bar=not args.json,
                         plant=config.plant, **backend)
    if args.json:
        print(json.dumps({"runs": [{k: r[k] for k in (*ROW_KEYS, "error") if k in r and (k != "error" or r[k])} for r in rows]}))
    else:
        print((out / "report.md").read_text())
        print(f"results in {out}")
    return _failed([r["error"] for r in rows if r.get("error")], len(rows), out)


def _failed(errors: list[str], runs: int, out: Path) -> int:
    """Exit code 1 with one line when any run failed (after its retry), else 0."""
    import sys

    if errors:
        print(f"bha sweep: failed: {len(errors)} of {runs} runs failed after a retry, e.g. {c.printable(errors[0])} (all errors: "
              f"{out / 'report.md'})", file=sys.stderr)
        return 1
    return 0
