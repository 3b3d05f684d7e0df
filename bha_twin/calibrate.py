"""Calibrate segment 3 against the published Table I "before" rows, with an identifiability report.

    bha calibrate --table1 [--params NAME,...] [--max-nfev 40] [--twin-params START.json] [--out models/twin_params.json]
    python -m bha.twin.calibrate [--max-nfev 40] [--out models/twin_params.json]   # the same fit, from the packaged file

Least squares (scipy.optimize.least_squares, trust-region reflective, bounded to physically plausible
values) over the eleven parameters that wear, print tolerance and construction leave free
(:data:`FITTED`): segment 3's three rest lengths (the set of each chamber's folds), its three chambers'
wall stiffness (wall thickness varies within one print) and the frame, two chambers' area scale
(chamber 1's stays 1: statically only force/stiffness ratios are identifiable), chamber 3's extension
stop (how far the worn chamber unfolds) and the cables' bundle spacing. Chambers 1 and 2 never reach
their stops in Table I (a fit of all three leaves their Jacobian columns zero), so their stops are not
fitted. The objective is the sum of
the residuals' eighth powers (least_squares on r |r|^3 / 4), close to the largest error, on which the
contract is (<= 2.5 mm): a plain sum of squares lets the largest grow to spare the others (measured
while the fit was designed, creep exponent 0.04: rms 1.46 / max 3.09 mm against 1.53 / 2.24 mm; the
shipped fit, exponent 0.01: rms 1.53 / max 2.18 mm, models/twin_params.json). The chambers' areas come from the section
(bha.twin.section), not from the fit. Each residual evaluation builds the twin with the trial parameters
(segments 1, 2 derived from them), runs the Table I protocol of bha.twin.twin_ranges (open loop, 20 s
per combination from the relaxed state; gravity, hysteresis, creep and pneumatics on) and compares the
differenced cable readings with the five published rows (15 numbers).

Identifiability: the Jacobian of the residuals at the solution gives the singular values, the condition
number (on parameters scaled by their bounds' span) and the parameter correlations of the linearised
fit (J^T J)^-1. The fitted values go to a parameter file (bha.twin.param_file; the shipped one is
models/twin_params.json) with the report. The fit starts from the shipped values, so re-running it is a
fixed-point check. The paper's numbers are the *target* of the fit; the twin's Table I is always
measured from its physics.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from bha.io import atomic_write_json
from bha.twin import param_file
from bha.twin.twin import NoiseParams, TwinPlant
from bha.twin.twin_params import ModelConfig, TwinParams, apply_values, default_params
from bha.twin.twin_ranges import PAPER_TABLE1_SEG3, measure_segment, relaxed_state

COMMAND = "python -m bha.twin.calibrate"
_ROWS = np.array([list(k) for k in PAPER_TABLE1_SEG3], dtype=float)
_TARGET = np.array(list(PAPER_TABLE1_SEG3.values()))
S3 = "segments[2]."

# Candidate parameters: path -> (unit, lower, upper bound), the physically plausible range. "field[i]" is
# one chamber's entry of a per-chamber field; a bare per-chamber field sets all three alike.
PARAMETERS: dict[str, tuple[str, float, float]] = {
    **{f"{S3}rest_length[{i}]": ("m", 0.165, 0.200) for i in range(3)},
    **{f"{S3}wall_stiffness{k}": ("N/m", 1000.0, 40000.0) for k in ("", "[0]", "[1]", "[2]")},  # a polyamide chamber
    f"{S3}frame_axial": ("N/m", 0.0, 40000.0),
    # three chambers of one print: within +-15 % of their sector's area
    **{f"{S3}area_scale[{i}]": ("1", 0.85, 1.15) for i in (1, 2)},
    f"{S3}stop_min": ("m", 0.160, 0.185),  # folds touching 0-2.5 cm below the rest length
    # fully unfolded: above the home posture 0.225 m (a comfortable mid-range posture), below 0.30 m
    **{f"{S3}stop_max{k}": ("m", 0.230, 0.300) for k in ("", "[0]", "[1]", "[2]")},
    f"{S3}k_stop_cubic": ("N/m^3", 1e8, 3e9),  # stiffer stops need a shorter timestep (twin_params)
    "structure.cable_spacing": ("m", 0.0, 0.010),  # the bundle's cables side by side in one eyelet block
}
FITTED: tuple[str, ...] = (
    *(f"{S3}rest_length[{i}]" for i in range(3)), f"{S3}area_scale[1]", f"{S3}area_scale[2]",
    f"{S3}stop_max[2]", f"{S3}frame_axial", "structure.cable_spacing", *(f"{S3}wall_stiffness[{i}]" for i in range(3)),
)


def _get(params: TwinParams, path: str) -> float:
    """The value at ``path`` (a bare per-chamber field: its mean)."""
    obj: object = params
    for part in path.split("."):
        name, _, idx = part.partition("[")
        obj = getattr(obj, name)
        if idx:
            obj = obj[int(idx[:-1])]  # type: ignore[index]
    return float(np.mean(obj)) if isinstance(obj, tuple) else float(obj)  # type: ignore[arg-type]


def bounds(fit: tuple[str, ...] = FITTED) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lower and upper bounds of the parameters ``fit``."""
    return np.array([PARAMETERS[n][1] for n in fit]), np.array([PARAMETERS[n][2] for n in fit])


def to_vector(params: TwinParams, fit: tuple[str, ...] = FITTED) -> NDArray[np.float64]:
    """The parameters ``fit`` of ``params``."""
    return np.array([_get(params, n) for n in fit])


def values(v: NDArray[np.float64], base: TwinParams, fit: tuple[str, ...] = FITTED) -> dict[str, object]:
    """The fitted values as a parameter file's ``parameters`` (whole fields: lists for per-chamber ones)."""
    out: dict[str, object] = {}
    for name, x in zip(fit, v):
        field, _, idx = name.rpartition("[") if name.endswith("]") else (name, "", "")
        current = out.get(field) if idx else None
        whole = getattr(base.segments[2], field[len(S3):]) if field.startswith(S3) else None
        if idx:
            entries = list(current if current is not None else whole)  # type: ignore[arg-type]
            entries[int(idx[:-1])] = float(x)
            out[field] = entries
        elif isinstance(whole, tuple):
            out[name] = [float(x)] * len(whole)
        else:
            out[name] = float(x)
    return out


def from_vector(v: NDArray[np.float64], base: TwinParams, fit: tuple[str, ...] = FITTED) -> TwinParams:
    """``base`` with the values of ``v`` (segments 1, 2 derived from segment 3)."""
    return apply_values(values(v, base, fit), base)


def table1_seg3(params: TwinParams, config: ModelConfig = ModelConfig()) -> NDArray[np.float64]:
    """The twin's segment-3 lengths (5, 3) [m] for the five published rows, with parameters ``params``."""
    plant = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0), config=replace(config, params=params))
    _, lengths = measure_segment(plant, 2, combos=_ROWS, relaxed=relaxed_state(plant))
    return lengths


def identifiability(jac: NDArray[np.float64], names: tuple[str, ...] = FITTED) -> dict:
    """Singular values, condition number and parameter correlations of a residual Jacobian (15, p).

    ``jac`` is d(residual [mm]) / d(parameter scaled to [0, 1] over its bounds).
    """
    sv = np.linalg.svd(jac, compute_uv=False)
    cov = np.linalg.pinv(jac.T @ jac)
    sd = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    corr = np.clip(cov / np.outer(sd, sd), -1.0, 1.0)
    pairs = sorted(((abs(corr[i, j]), names[i], names[j], float(corr[i, j])) for i in range(len(names)) for j in range(i)), reverse=True)
    return {
        "parameters": len(names),
        "data": int(jac.shape[0]),
        "singular_values": sv.round(4).tolist(),
        "condition_number": float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf"),
        "correlation": corr.round(3).tolist(),
        "strongest_correlations": [{"a": a, "b": b, "corr": round(c, 3)} for _, a, b, c in pairs[:5]],
    }


def calibrate(
    max_nfev: int = 40, start: TwinParams | None = None, fit: tuple[str, ...] = FITTED, verbose: bool = False,
    target: NDArray[np.float64] = _TARGET,
) -> tuple[TwinParams, dict]:
    """Fit the parameters ``fit`` to ``target`` (5, 3) [m] (default: Table I "before", segment 3).

    Returns the parameters and the report (residuals [mm], identifiability).
    """
    start = start if start is not None else default_params()
    target = np.asarray(target, dtype=np.float64)
    if target.shape != (5, 3) or not np.all(np.isfinite(target)):
        raise ValueError(f"target: need five finite rows of three lengths, got shape {target.shape}")
    t0 = time.perf_counter()
    lb, ub = bounds(fit)
    count = [0]

    def residual(s: NDArray[np.float64]) -> NDArray[np.float64]:
        r = (table1_seg3(from_vector(lb + s * (ub - lb), start, fit)) - target).ravel() * 1e3  # [mm]
        count[0] += 1
        if verbose:
            print(f"  evaluation {count[0]}: max |residual| {np.abs(r).max():.2f} mm", flush=True)
        return r

    def near_max(s: NDArray[np.float64]) -> NDArray[np.float64]:
        r = residual(s)
        return np.sign(r) * np.abs(r) ** 4 / 4.0  # its sum of squares is sum(r^8) / 16 (module docstring)

    x0 = np.clip((to_vector(start, fit) - lb) / (ub - lb), 1e-6, 1 - 1e-6)
    res = least_squares(near_max, x0, bounds=(0.0, 1.0), diff_step=1e-3, max_nfev=max_nfev, x_scale="jac")
    res.fun = residual(res.x)
    value = lb + res.x * (ub - lb)
    params = from_vector(value, start, fit)
    # The optimizer's Jacobian zeroes parameters at a bound: the identifiability comes from a fresh
    # finite-difference Jacobian at the solution (one-sided at a bound), on the same scaled parameters.
    jac = np.empty((res.fun.size, len(fit)))
    for c in range(len(fit)):
        h = 2e-3 if res.x[c] + 2e-3 <= 1.0 else -2e-3
        x = res.x.copy()
        x[c] += h
        jac[:, c] = (residual(x) - res.fun) / h
    report = {
        "command": COMMAND,
        "evaluations": count[0],
        "status": int(res.status),
        "wall_s": round(time.perf_counter() - t0, 1),
        "residual_mm": res.fun.reshape(5, 3).round(3).tolist(),
        "max_abs_residual_mm": float(np.abs(res.fun).max()),
        "rms_residual_mm": float(np.sqrt(np.mean(res.fun**2))),
        "rows": ["".join(str(int(c)) for c in r) for r in _ROWS],
        "fitted": {n: {"value": float(v), "unit": PARAMETERS[n][0], "bounds": [PARAMETERS[n][1], PARAMETERS[n][2]], "at_bound": bool(min(x, 1 - x) < 1e-3)}
                   for n, v, x in zip(fit, value, res.x)},
        "fixed": {"k_stop_cubic_N_m3": start.segments[2].k_stop_cubic, "stop_min_m": start.segments[2].stop_min,
                  "torsion_ratio": start.segments[2].torsion_ratio, "section": asdict(start.section)},
        "identifiability": identifiability(jac, fit),
    }
    return params, report


def parameter_file(params: TwinParams, report: dict, fit: tuple[str, ...] = FITTED, command: str = COMMAND,
                   start: tuple[str, dict, str] | None = None) -> dict:
    """The parameter file (bha.twin.param_file) of a Table I fit; with ``start`` (the path, document and
    SHA-256 of the file the fit started from), that file's values with the fitted ones replaced."""
    import bha

    fitted_to = {"target": "Table I 'before', segment 3 ([paper] II-C): five rows of three lengths", "command": command,
                 "package_version": bha.__version__, "parameters": list(fit)}
    parameters = values(to_vector(params, fit), params, fit)
    if start is not None:
        path, doc, sha = start
        fitted_to["start"] = {"path": path, "sha256": sha}
        parameters = {**doc["parameters"], **parameters}  # a fit of a few names keeps the others' values
    return {"format": param_file.FORMAT, "fitted_to": fitted_to, "parameters": parameters, "report": {**report, "command": command}}


def table1_file(start_path: str, fit: tuple[str, ...] = FITTED, max_nfev: int = 40, command: str = COMMAND,
                verbose: bool = False) -> dict:
    """The parameter file of a Table I fit of ``fit`` starting from the parameter file ``start_path``."""
    import hashlib

    from bha.io import read_input_bytes

    sha = hashlib.sha256(read_input_bytes(start_path)).hexdigest()  # recorded: which start file the fit came from
    doc = param_file.read(start_path)
    params, report = calibrate(max_nfev, start=apply_values(doc["parameters"]), fit=fit, verbose=verbose)
    return parameter_file(params, report, fit, command, (start_path, doc, sha))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1].strip(), formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--max-nfev", type=int, default=40, help="maximum residual evaluations (~1 s each)")
    parser.add_argument("--fit", nargs="+", default=list(FITTED), choices=sorted(PARAMETERS), metavar="NAME",
                        help=f"parameters to fit (choose from {', '.join(PARAMETERS)})")
    parser.add_argument("--out", type=Path, default=param_file.packaged_path(), help="parameter file to write (json)")
    args = parser.parse_args()
    doc = table1_file(str(param_file.packaged_path()), tuple(args.fit), args.max_nfev, verbose=True)
    report = doc["report"]
    atomic_write_json(args.out, doc)
    ident = report["identifiability"]
    print(f"calibration: {report['evaluations']} evaluations, {report['wall_s']} s, max |residual| {report['max_abs_residual_mm']:.2f} mm")
    print(f"identifiability: {ident['parameters']} parameters, {ident['data']} data, condition number {ident['condition_number']:.1f}")
    for c in ident["strongest_correlations"]:
        print(f"  corr({c['a']}, {c['b']}) = {c['corr']:+.3f}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
