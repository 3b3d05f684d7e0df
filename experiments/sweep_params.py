"""Sweep parameters: ``NAME=V1,V2,...`` over a field of the trial, babbling, feedback or twin config.

Names: ``trial.<field>`` (bha.experiments.babble.TrialConfig, e.g. ``trial.sample_rate_hz``),
``babbling.<field>`` (bha.learning.goal_babbling.BabblingConfig: ``babbling.sigma``, ``babbling.radius``,
``babbling.rate``), ``feedback.<field>`` (bha.learning.feedback.FeedbackConfig, with ``trial.feedback=true``)
and ``twin.<field>`` (bha.twin.twin_params.ModelConfig, dotted into its parameters, e.g.
``twin.stiffness_scale``, ``twin.params.pneumatics.conductance``; ``--plant twin`` only). Values are
read by the field's type: numbers, ``true``/``false``, words, ``none`` for an optional field. Several
names give the product of their values.
"""

from __future__ import annotations

import functools
import itertools
import math
import types
import typing
from dataclasses import fields, is_dataclass, replace
from typing import Any

from bha.twin.twin_params import replace_path

ROOTS = ("trial", "babbling", "feedback", "twin")
SET_ELSEWHERE = {"trial.plant": "--plant", "trial.seed": "--seed", "trial.trials": "--seeds", "trial.targets": "the targets file",
                 "trial.twin_params": "--twin-params"}  # files: read and hashed once per run, not per setting

Params = tuple[tuple[str, Any], ...]  # (name, value) pairs, in the order the names were given


def _root_class(root: str) -> type:
    if root == "trial":
        from bha.experiments.babble import TrialConfig

        return TrialConfig
    if root == "babbling":
        from bha.learning.goal_babbling import BabblingConfig

        return BabblingConfig
    if root == "feedback":
        from bha.learning.feedback import FeedbackConfig

        return FeedbackConfig
    from bha.twin.twin_params import ModelConfig

    return ModelConfig


@functools.lru_cache(maxsize=256)
def _field_type(name: str) -> type:
    return field_type(name)  # type hints resolved once per name, not once per value


def field_type(name: str) -> type:
    """The type of the scalar field ``name`` (ValueError naming it when there is none)."""
    root, _, path = name.partition(".")
    if root not in ROOTS or not path:
        raise ValueError(f"{name}: unknown parameter; names start with {', '.join(r + '.' for r in ROOTS)} (e.g. babbling.sigma)")
    if name in SET_ELSEWHERE:
        raise ValueError(f"{name}: set by {SET_ELSEWHERE[name]}, not swept")
    cls: Any = _root_class(root)
    parts = path.split(".")
    for i, part in enumerate(parts):
        hints = typing.get_type_hints(cls) if is_dataclass(cls) else {}
        if part not in hints or part not in {f.name for f in fields(cls)}:
            known = ", ".join(sorted(f.name for f in fields(cls))) if is_dataclass(cls) else "none"
            raise ValueError(f"{name}: unknown parameter ({'.'.join([root, *parts[:i]])} has {known})")
        cls = hints[part]
    if is_dataclass(cls) or _scalar(cls) is None:
        raise ValueError(f"{name}: not a number, flag or word (a {getattr(cls, '__name__', cls)}); name one of its fields")
    return cls


def _scalar(tp: Any) -> tuple[type, bool] | None:
    """(base type, optional) of a bool/int/float/str annotation, possibly ``| None``; else None."""
    args = typing.get_args(tp) if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union else ()
    optional = type(None) in args
    if args:
        rest = [a for a in args if a is not type(None)]
        if len(rest) != 1:
            return None
        tp = rest[0]
    return (tp, optional) if tp in (bool, int, float, str) else None


def parse_value(name: str, text: str) -> Any:
    """``text`` as a value of field ``name`` (ValueError naming both)."""
    base, optional = _scalar(_field_type(name))  # type: ignore[misc]
    t = text.strip()
    if len(t) > 100:  # no number, flag or word of a config is longer; int() of 10^6 digits takes seconds
        raise ValueError(f"{name}={t[:20]}...: {len(t)} characters, not a value")
    if optional and t.lower() == "none":
        return None
    try:
        if base is bool:
            if t.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError
            return t.lower() in ("true", "1", "yes")
        if base is int:
            return int(t)
        if base is float:
            v = float(t)
            if not math.isfinite(v):
                raise ValueError
            return v
    except ValueError:
        kind = {bool: "true or false", int: "an integer", float: "a finite number"}[base]
        raise ValueError(f"{name}={text}: need {kind}{' or none' if optional else ''}") from None
    if not t:
        raise ValueError(f"{name}={text}: need a word")
    return t


def parse_axis(text: str) -> tuple[str, tuple[Any, ...]]:
    """``NAME=V1,V2,...`` -> (name, values) (ValueError naming what is wrong)."""
    from bha.experiments.engine.limits import RUNS_MAX

    name, eq, values = text.partition("=")
    name = name.strip()
    if not eq or not name or not values.strip():
        raise ValueError(f"{text[:80]}: need NAME=V1,V2,... (e.g. babbling.sigma=0.0025,0.005)")
    if values.count(",") >= RUNS_MAX:  # counted before any value is read
        raise ValueError(f"{name}: {values.count(',') + 1} values, more than the {RUNS_MAX} points a sweep may have")
    field_type(name)  # an unknown name is named before its values are read
    vals = tuple(parse_value(name, v) for v in values.split(","))
    if len(set(map(repr, vals))) != len(vals):
        seen: set[str] = set()
        raise ValueError(f"{name}: the value {next(v for v in map(repr, vals) if v in seen or seen.add(v))} is repeated")
    return name, vals


def grid(axes: list[tuple[str, tuple[Any, ...]]]) -> list[Params]:
    """Every combination of the axes' values (the first name varies slowest)."""
    from bha.experiments.engine.limits import RUNS_MAX

    names = [n for n, _ in axes]
    if len(set(names)) != len(names):
        raise ValueError(f"{', '.join(sorted({n for n in names if names.count(n) > 1}))}: given twice")
    points = math.prod(len(v) for _, v in axes)
    if points > RUNS_MAX:  # counted before the product is built
        raise ValueError(f"{', '.join(names)}: {points} settings, more than the {RUNS_MAX} points a sweep may have")
    return [tuple(zip(names, combo)) for combo in itertools.product(*(v for _, v in axes))]


def apply(trial: Any, params: Params) -> Any:
    """The TrialConfig ``trial`` with ``params`` set; ``twin.*`` names go to ``trial.twin`` (ValueError
    naming the parameter whose value a config refuses)."""
    for name, value in params:
        root, _, path = name.partition(".")
        try:
            if root == "twin":
                if trial.plant != "twin":
                    raise ValueError("only with --plant twin")
                twin = tuple((k, v) for k, v in trial.twin if k != path) + ((path, value),)
                trial = replace(trial, twin=twin)
                trial.model_config()  # the model's own checks, now
            elif root == "trial":
                trial = replace_path(trial, path, value)
            else:
                attr = "babbling" if root == "babbling" else "feedback_config"
                trial = replace(trial, **{attr: replace_path(getattr(trial, attr), path, value)})
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{name}={value}: {exc}") from None
    if not trial.feedback and any(n.startswith("feedback.") for n, _ in params):
        raise ValueError(f"{next(n for n, _ in params if n.startswith('feedback.'))}: the feedback protocol is off; add trial.feedback=true")
    return trial


def label(params: Params) -> str:
    """A folder name for a setting: ``babbling.sigma=0.0025__babbling.radius=0.1``."""
    return "__".join(f"{n}={v:g}" if isinstance(v, float) else f"{n}={v}" for n, v in params) or "base"
