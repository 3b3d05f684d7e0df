"""Fit named twin parameters to robot logs (bha.twin.twin_log): ``bha calibrate LOG ... --params ...``.

Each residual evaluation builds the twin with the trial parameters and replays every log open loop: from
the ``relaxed`` state, each row's ``pressure_setpoint`` is held for one sample period on the valves
(:meth:`TwinPlant.hold_pressure`, the same code that recorded a twin's log), and the simulated lengths,
palm and chamber pressures are compared with the logged ones at the next row. Residuals are scaled by a
nominal resolution (1 mm for lengths and palm, 0.01 bar for chamber pressure) so that the three kinds
weigh alike; palm rows that dropped out (NaN) are left out. The head of each log (``1 - holdout``) is
fitted; its tail is predicted with the fitted values and reported.

The optimiser is scipy.optimize.least_squares (trust-region reflective, parameters scaled to [0, 1] over
their bounds, forward differences). Not mujoco.sysid: its rollout (sysid_rollout or a custom-rollout
hook) would have to carry the twin's Python-side valve and chamber model and its length controller
anyway, its parameters rebuild the model from our own TwinParams (segments 1 and 2 derived from
segment 3), and it needs the ``mujoco[sysid]`` extra's dependencies (absl is missing without it), so
it would add a dependency and contribute only the optimiser loop. The confidence intervals use the
same linearisation as sysid's ``calculate_intervals``: cov = s^2 (J^T J)^-1 with s^2 = RSS / (m - p)
and a Student-t quantile; they assume white residuals, so on a real robot's (correlated, model-error)
residuals they are too narrow.

Bounds: the parameter's plausible range where its declaration gives one (bha.twin.param_meta), the
Table I fit's bounds (bha.twin.calibrate.PARAMETERS) otherwise, else 0.5x..2x its starting value.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.special import stdtrit

from bha.twin import param_file
from bha.twin.calibrate import PARAMETERS, _get
from bha.twin.param_meta import rows
from bha.twin.twin import NoiseParams, TwinPlant
from bha.twin.twin_log import TwinLog
from bha.twin.twin_params import ModelConfig, TwinParams, apply_values

SCALE = {"lengths": 1e-3, "palm": 1e-3, "chamber_pressure": 0.01}  # [m], [m], [bar]: one unit of residual
MIN_SAMPLES_PER_PARAM = 50  # fitted rows per named parameter below which the fit refuses to start


def _meta() -> dict[str, dict[str, Any]]:
    return {path: meta for path, _, meta in rows(ModelConfig().params)}


def _field_of(name: str) -> tuple[str, int | None]:
    """``segments[2].wall_stiffness[1]`` -> (``segments[2].wall_stiffness``, 1); a bare name -> (name, None)."""
    if name.endswith("]") and "[" in name.rsplit(".", 1)[-1]:
        field, _, idx = name.rpartition("[")
        return field, int(idx[:-1])
    return name, None


def check_names(names: Sequence[str], start: TwinParams) -> dict[str, tuple[float, float, float]]:
    """name -> (start value, lower, upper bound) of each parameter to fit; ValueError naming a bad one."""
    if not names:
        raise ValueError("--params: name at least one parameter")
    if len(set(names)) != len(names):
        raise ValueError(f"--params: a parameter is named twice ({', '.join(names)})")
    meta, out = _meta(), {}
    for name in names:
        field, idx = _field_of(name)
        try:
            whole = _value_at(start, field)
            if idx is not None and not (isinstance(whole, tuple) and 0 <= idx < len(whole)):
                raise IndexError(idx)
            value = _get(start, name)
        except (AttributeError, IndexError, ValueError, TypeError):
            raise ValueError(f"--params: {name}: no such twin parameter (names as in models/README.md's table, "
                             "e.g. pneumatics.conductance, segments[2].wall_stiffness[0])") from None
        m = meta.get(field, {})
        if m.get("source") in ("const", "model") or isinstance(value, bool):
            raise ValueError(f"--params: {name}: a {m.get('source')} value, not something to fit")
        lo, hi = m.get("lo"), m.get("hi")
        if isinstance(lo, tuple):  # a per-element range (hysteresis): the entry's, or the span of all
            lo, hi = (lo[idx], hi[idx]) if idx is not None else (min(lo), max(hi))
        if lo is None and name in PARAMETERS:
            lo, hi = PARAMETERS[name][1:]
        if lo is None:
            lo, hi = sorted((0.5 * value, 2.0 * value))
        if not (lo < hi) or value == 0.0 and lo == hi:
            raise ValueError(f"--params: {name}: no range to fit it in (start {value:g})")
        out[name] = (float(np.clip(value, lo, hi)), float(lo), float(hi))
    return out


def _value_at(params: Any, path: str) -> Any:
    obj = params
    for part in path.split("."):
        name, _, idx = part.partition("[")
        obj = getattr(obj, name)
        if idx:
            obj = obj[int(idx[:-1])]
    return obj


def values_of(names: Sequence[str], x: NDArray[np.float64], start: TwinParams) -> dict[str, Any]:
    """Parameter-file values (whole fields; lists for tuples) of the fitted ``x`` on ``start``."""
    out: dict[str, Any] = {}
    for name, v in zip(names, x):
        field, idx = _field_of(name)
        whole = _value_at(start, field)
        if idx is not None:
            entries = list(out.get(field, whole))
            entries[idx] = float(v)
            out[field] = entries
        elif isinstance(whole, tuple):
            out[field] = [float(v)] * len(whole)
        else:
            out[field] = type(whole)(v) if isinstance(whole, int) else float(v)
    return out


def replay(log: TwinLog, params: TwinParams, config: ModelConfig = ModelConfig()) -> dict[str, NDArray[np.float64]]:
    """The noise-free twin's lengths (N, 9) [m], palm (N, 3) [m] and chamber pressures (N, 9) [bar] for
    the logged valve commands, from the relaxed state (row 0: that state)."""
    plant = TwinPlant(seed=0, sample_period=log.sample_period, noise=NoiseParams(0.0, 0.0), config=replace(config, params=params))
    n = log.samples
    out = {"lengths": np.empty((n, 9)), "palm": np.empty((n, 3)), "chamber_pressure": np.empty((n, 9))}
    obs = plant.relax()
    for i in range(n):
        if i:
            obs = plant.hold_pressure(log.pressure_setpoint[i - 1], seconds=log.sample_period)
        out["lengths"][i], out["palm"][i], out["chamber_pressure"][i] = obs.q, obs.x, obs.extra["pressure"]
    return out


def _errors(log: TwinLog, sim: dict[str, NDArray[np.float64]], rows_: slice) -> list[NDArray[np.float64]]:
    """Scaled residuals of rows ``rows_`` (row 0, the common start, never counts)."""
    out = []
    for name in ("lengths", "palm", "chamber_pressure"):
        measured = getattr(log, name)
        if measured is None:
            continue
        r = (sim[name][rows_] - measured[rows_]) / SCALE[name]
        out.append(r[np.isfinite(r)])  # palm dropouts
    return out


def _split(log: TwinLog, holdout: float) -> int:
    """Rows [0, n_fit) are fitted, [n_fit, N) held out."""
    return max(2, int(round(log.samples * (1.0 - holdout))))


def check_logs(logs: Sequence[TwinLog], names: Sequence[str], holdout: float) -> None:
    """Enough fitted rows for the named parameters, and a period the twin can replay (ValueError naming the log)."""
    for log in logs:
        ticks = log.sample_period * 25.0  # the twin's controller rate (bha.twin.length_controller)
        if abs(ticks - round(ticks)) > 1e-6 or round(ticks) < 1:
            raise ValueError(f"{log.source}: sample_period: {log.sample_period:g} s is not a multiple of the twin's 0.04 s valve tick")
        if not np.isfinite(log.palm[: _split(log, holdout)]).all(axis=1).any():
            raise ValueError(f"{log.source}: palm: every row of the fitted part (before the hold-out tail) is NaN")
    fitted = sum(_split(log, holdout) - 1 for log in logs)
    if fitted < MIN_SAMPLES_PER_PARAM * len(names):
        raise ValueError(f"{', '.join(log.source for log in logs)}: {fitted} fitted rows, too short to identify {len(names)} "
                         f"parameter(s) (need >= {MIN_SAMPLES_PER_PARAM} per parameter)")


def fit(logs: Sequence[TwinLog], names: Sequence[str], start: TwinParams, holdout: float = 0.2, max_nfev: int = 30,
        config: ModelConfig = ModelConfig(), verbose: bool = False) -> tuple[TwinParams, dict[str, Any]]:
    """Fit ``names`` to ``logs`` starting from ``start``; returns the fitted TwinParams and the report."""
    t0 = time.perf_counter()
    names = list(names)
    spec = check_names(names, start)
    check_logs(logs, names, holdout)
    x0 = np.array([spec[n][0] for n in names])
    lb, ub = np.array([spec[n][1] for n in names]), np.array([spec[n][2] for n in names])
    splits = [_split(log, holdout) for log in logs]
    count = [0]

    def params_at(s: NDArray[np.float64]) -> TwinParams:
        return apply_values(values_of(names, lb + s * (ub - lb), start), start)

    def residual(s: NDArray[np.float64]) -> NDArray[np.float64]:
        p = params_at(s)
        parts = [r for log, k in zip(logs, splits) for r in _errors(log, replay(_head(log, k), p, config), slice(1, k))]
        count[0] += 1
        out = np.concatenate(parts)
        if verbose:
            print(f"  rollout {count[0]}: rms {np.sqrt(np.mean(out**2)):.4g}", flush=True)
        return out

    s0 = np.clip((x0 - lb) / (ub - lb), 1e-6, 1 - 1e-6)
    res = least_squares(residual, s0, bounds=(0.0, 1.0), diff_step=1e-3, max_nfev=max_nfev, x_scale="jac")
    value = lb + res.x * (ub - lb)
    fitted = params_at(res.x)
    m, p = res.fun.size, len(names)
    # least_squares' own res.jac is its "modified" Jacobian (trf with bounds scales it, and it zeroed a
    # column here): the intervals come from a fresh forward-difference Jacobian at the solution instead,
    # stepping into the box at a bound.
    r0 = residual(res.x)
    jac = np.empty((m, p))
    for c in range(p):
        h = 1e-3 if res.x[c] + 1e-3 <= 1.0 else -1e-3
        x = res.x.copy()
        x[c] += h
        jac[:, c] = (residual(x) - r0) / h  # per unit of the [0, 1]-scaled parameter: comparable columns
    s2 = float(r0 @ r0) / max(1, m - p)
    cov, half, corr = _intervals(jac, s2, m - p)
    half = half * (ub - lb)  # back to each parameter's own unit
    at_bound = [bool(min(x, 1 - x) < 1e-3) for x in res.x]
    warnings = [f"{n}: at its bound {lb[i] if res.x[i] < 0.5 else ub[i]:g} (the interval is not meaningful)"
                for i, n in enumerate(names) if at_bound[i]]
    warnings += [f"{n}: not determined by these logs (the residuals do not change with it)" for i, n in enumerate(names) if not np.isfinite(half[i])]
    warnings += [f"{n}: weakly identified, the 95 % interval is +-{half[i] / abs(value[i]):.0%} of its value"
                 for i, n in enumerate(names) if value[i] != 0 and 0.1 * abs(value[i]) < half[i] < np.inf]
    warnings += [f"corr({names[i]}, {names[j]}) = {corr[i, j]:+.2f}: poorly separable" for i in range(p) for j in range(i) if abs(corr[i, j]) > 0.9]
    report = {
        "parameters": {n: {"value": float(value[i]), "ci_low": _finite(value[i] - half[i]), "ci_high": _finite(value[i] + half[i]),
                           "initial": float(x0[i]), "bounds": [float(lb[i]), float(ub[i])], "at_bound": at_bound[i]}
                       for i, n in enumerate(names)},
        "fit": _summary(logs, [replay(_head(log, k), fitted, config) for log, k in zip(logs, splits)], [slice(1, k) for k in splits]),
        "correlations": {a: {b: float(corr[i, j]) for j, b in enumerate(names) if j != i} for i, a in enumerate(names)},
        "warnings": warnings,
        "rollouts": count[0] + len(logs),
        "rss": float(r0 @ r0),
        "status": int(res.status),
        "residual_scale": dict(SCALE),
    }
    if holdout > 0:
        report["holdout"] = _summary(logs, [replay(log, fitted, config) for log in logs], [slice(k, None) for k in splits])
        report["rollouts"] += len(logs)
    report["wall_s"] = round(time.perf_counter() - t0, 1)
    return fitted, report


def _intervals(jac: NDArray[np.float64], s2: float, dof: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Covariance s^2 (J^T J)^-1, 95 % half-widths (Student t) and correlations; a parameter the data do
    not determine (J^T J singular along it) gets an infinite half-width, not a zero one."""
    h = jac.T @ jac
    lam, v = np.linalg.eigh(h)
    null = lam <= 1e-12 * max(float(lam.max()), 1e-300)
    inv = (v[:, ~null] / lam[~null]) @ v[:, ~null].T
    cov = s2 * inv
    var = np.where((np.abs(v[:, null]) > 1e-8).any(axis=1), np.inf, np.diag(cov)) if null.any() else np.diag(cov)
    half = np.sqrt(np.maximum(var, 0.0)) * float(stdtrit(max(1, dof), 0.975))
    sd = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    return cov, half, np.clip(cov / np.outer(sd, sd), -1.0, 1.0)


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None  # JSON has no infinity: an undetermined bound is null


def _head(log: TwinLog, k: int) -> TwinLog:
    """The first ``k`` rows of ``log`` (the fit never simulates the held-out tail)."""
    cut = {n: (None if getattr(log, n) is None else getattr(log, n)[:k]) for n in ("t", "pressure_setpoint", "lengths", "palm",
                                                                                  "chamber_pressure", "length_setpoint")}
    return replace(log, **cut)


def _summary(logs: Sequence[TwinLog], sims: Sequence[dict], parts: Sequence[slice]) -> dict[str, Any]:
    """Lengths rms, palm rms and mean (Euclidean) and chamber-pressure rms over ``parts`` of the logs."""
    dl, dp, dc = [], [], []
    for log, sim, sl in zip(logs, sims, parts):
        dl.append((sim["lengths"][sl] - log.lengths[sl]).ravel())
        e = np.linalg.norm(sim["palm"][sl] - log.palm[sl], axis=1)
        dp.append(e[np.isfinite(e)])
        if log.chamber_pressure is not None:
            dc.append((sim["chamber_pressure"][sl] - log.chamber_pressure[sl]).ravel())
    dl_, dp_ = np.concatenate(dl), np.concatenate(dp)
    out: dict[str, Any] = {"rows": int(sum(len(range(*sl.indices(log.samples))) for log, sl in zip(logs, parts))),
                           "lengths_rms_m": float(np.sqrt(np.mean(dl_**2))) if dl_.size else None,
                           "palm_rms_m": float(np.sqrt(np.mean(dp_**2))) if dp_.size else None,
                           "palm_mean_m": float(np.mean(dp_)) if dp_.size else None}
    if dc:
        out["chamber_pressure_rms_bar"] = float(np.sqrt(np.mean(np.concatenate(dc) ** 2)))
    return out


def parameter_file(names: Sequence[str], fitted: TwinParams, start_doc: dict[str, Any], start_path: str,
                   logs: Sequence[TwinLog], report: dict[str, Any], command: str) -> dict[str, Any]:
    """A ``bha-twin-params-v1`` document: the start file's values with the fitted ones, and what they were fitted to."""
    import bha

    x = np.array([_get(fitted, n) for n in names])
    return {
        "format": param_file.FORMAT,
        "fitted_to": {"target": "robot logs (bha-twin-log-v1)", "command": command, "package_version": bha.__version__,
                      "parameters": list(names), "start": start_path,
                      "logs": [{"path": log.source, "sha256": log.sha256, "rows": log.samples, "sample_period_s": log.sample_period}
                               for log in logs]},
        "parameters": {**start_doc.get("parameters", {}), **values_of(names, x, fitted)},
        "report": report,
    }
