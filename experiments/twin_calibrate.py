"""``bha calibrate LOG ... --params ...``: fit named twin parameters to logs and write a parameter file.

The fit is bha.twin.log_fit's (scipy least_squares around the twin's own replay; why not mujoco.sysid:
its docstring); this module reads the logs and the starting parameter file, calls it and writes the
result (bha.twin.param_file's ``bha-twin-params-v1``, atomically), which ``make_plant("twin",
params=PATH)`` loads.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bha.io import atomic_write_json
from bha.twin import log_fit, param_file
from bha.twin.twin_log import TwinLog, read_log
from bha.twin.twin_params import load_params

COMMAND = "bha calibrate"


@dataclass(frozen=True)
class CalibrateConfig:
    logs: tuple[str, ...]
    params: tuple[str, ...]
    out: str
    holdout: float = 0.2  # the tail of each log predicted, not fitted
    start: str = ""  # parameter file the fit starts from ("" = the packaged models/twin_params.json)
    max_nfev: int = 30  # residual evaluations (each a replay of every log)

    def __post_init__(self) -> None:
        if not 0.0 <= self.holdout < 0.9:
            raise ValueError(f"holdout: need a fraction in [0, 0.9), got {self.holdout}")
        if self.max_nfev < 1:
            raise ValueError(f"max_nfev: need >= 1, got {self.max_nfev}")

    def start_path(self) -> str:
        return self.start or str(param_file.packaged_path())


def check(config: CalibrateConfig) -> list[TwinLog]:
    """Everything before the fit: the logs, the start file, the names, the logs' length (ValueError naming them)."""
    logs = [read_log(p) for p in config.logs]
    start = load_params(config.start_path())
    log_fit.check_names(config.params, start)
    log_fit.check_logs(logs, config.params, config.holdout)
    return logs


def run(config: CalibrateConfig, verbose: bool = False) -> dict[str, Any]:
    """Fit, write the parameter file to ``config.out``; the report with ``out``."""
    logs = check(config)
    start_doc = param_file.read(config.start_path())
    start = load_params(config.start_path())
    fitted, report = log_fit.fit(logs, config.params, start, config.holdout, config.max_nfev, verbose=verbose)
    doc = log_fit.parameter_file(config.params, fitted, start_doc, config.start_path(), logs, report, COMMAND)
    atomic_write_json(Path(config.out), doc)
    return {**report, "out": str(config.out)}


TABLE1_COMMAND = "bha calibrate --table1"


@dataclass(frozen=True)
class Table1Config:
    """The Table I "before" fit of segment 3 (bha.twin.calibrate), written as a parameter file."""

    out: str  # parameter file to write (the cli's default: the packaged models/twin_params.json)
    params: tuple[str, ...] = ()  # names of bha.twin.calibrate.PARAMETERS (() = its FITTED eleven)
    start: str = ""  # parameter file the fit starts from ("" = the packaged one; re-running it is a fixed-point check)
    max_nfev: int = 40  # residual evaluations (each a Table I measurement, about 1 s)

    def __post_init__(self) -> None:
        from bha.twin.calibrate import PARAMETERS

        unknown = [n for n in self.params if n not in PARAMETERS]
        if unknown:
            raise ValueError(f"params: {unknown[0]!r} is not a Table I fit parameter; choose from {', '.join(PARAMETERS)}")
        if len(set(self.params)) != len(self.params):
            raise ValueError(f"params: a name given twice ({', '.join(self.params)})")
        if self.max_nfev < 1:
            raise ValueError(f"max_nfev: need >= 1, got {self.max_nfev}")

    def fit(self) -> tuple[str, ...]:
        from bha.twin.calibrate import FITTED

        return self.params or FITTED

    def start_path(self) -> str:
        return self.start or str(param_file.packaged_path())


def run_table1(config: Table1Config, verbose: bool = False) -> dict[str, Any]:
    """Fit, write the parameter file to ``config.out``; the report with ``out``."""
    from bha.twin.calibrate import table1_file

    load_params(config.start_path())  # the start file's values apply, before the minutes of fitting
    doc = table1_file(config.start_path(), config.fit(), config.max_nfev, TABLE1_COMMAND, verbose)
    atomic_write_json(Path(config.out), doc)
    return {**doc["report"], "out": str(config.out)}
