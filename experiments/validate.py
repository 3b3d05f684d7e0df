"""Validate a plant against the paper's measurements (`bha validate NAME --plant cc|twin`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np



def cc_fig3(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict[str, Any]:
    """Fig. 3 on the CC model: effector spread for lengths ~ N(0.225 m, 5 mm).

    The keys are the twin's (bha.experiments.twin_validation.validate_fig3), so both plants' results
    compare key by key; ``saturated_fraction`` here is the fraction of postures outside the actuation
    ranges Q (which the CC plant would project; this validation uses the lengths as drawn, as Fig. 3).
    """
    from bha.twin.calibration import Fig3Protocol, calibrate_effector_offset, fig3_postures  # scipy: only when run
    from bha.twin.geometry import BHAGeometry
    from bha.twin.kinematics import forward
    from bha.twin.ranges import ActuationRanges

    protocol = Fig3Protocol(n_postures=2_000 if quick else 20_000)
    geometry = BHAGeometry()
    q = fig3_postures(protocol, np.random.default_rng(seed))
    x = forward(q, geometry)
    std = x.std(axis=0)
    rel = (std - np.array(protocol.paper_std)) / np.array(protocol.paper_std)
    result = {
        "std_cm": (100 * std).round(3).tolist(),
        "paper_std_cm": [round(100 * s, 6) for s in protocol.paper_std],
        "relative_error": rel.round(4).tolist(),
        "within_15pct": bool(np.all(np.abs(rel) <= 0.15)),
        "n": protocol.n_postures,
        "saturated_fraction": int(np.count_nonzero(~ActuationRanges.load().contains(q))) / len(q),
        "cc_std_cm": (100 * std).round(3).tolist(),  # the plant is the CC model itself
        "seed": seed,
        "effector_offset_m": geometry.effector_offset,
        "calibrated_effector_offset_m": round(calibrate_effector_offset(geometry, protocol, seed), 4),
    }
    if out is not None:
        from bha.experiments.validation_plots import fig3

        result["plot"] = fig3(x, result["paper_std_cm"], "cc", Path(out), "fig3_cc.png")
    return result


CC_VALIDATIONS: dict[str, Callable[..., dict[str, Any]]] = {"fig3": cc_fig3}


def validations(plant: str) -> dict[str, Callable[..., dict[str, Any]]]:
    if plant == "cc":
        return CC_VALIDATIONS
    if plant == "twin":
        from bha.experiments.twin_validation import VALIDATIONS

        return VALIDATIONS
    raise ValueError(f"--plant: unknown plant {plant!r}; choose cc or twin")




def takes_model(validation: Callable[..., dict[str, Any]]) -> bool:
    """Whether a validation runs on a given twin (its ``model=``: a --twin-params file's values)."""
    import inspect

    return "model" in inspect.signature(validation).parameters


def run_validation(config: dict[str, Any], out: Path | None = None) -> dict[str, Any]:
    """Run the validation ``config`` names (validation, plant, quick, seed, noise, twin_params: what
    `bha validate` takes) and return its result, naming its input files with their SHA-256 (taken before
    the file is read). With ``out`` the call writes a run folder of its own (bha.experiments.run_summary):
    config.json, the result as NAME_PLANT.json, the validation's plot, and report.md / report.html with its
    key numbers (bha.experiments.validate_report)."""
    from bha.experiments.engine.run_folder import input_record

    inputs = {"twin_params": config.get("twin_params") or None}
    record = input_record(inputs)
    options: dict[str, Any] = {"noise": True} if config.get("noise") else {}
    if inputs["twin_params"]:
        from bha.twin.twin_params import ModelConfig, load_params

        options["model"] = ModelConfig(params=load_params(str(inputs["twin_params"])))
    validation = validations(config["plant"])[config["validation"]]
    if out is None:
        result = validation(quick=config["quick"], seed=config["seed"], **options)
        return {**result, "inputs": record} if record else result
    from bha.experiments.run_summary import one_run
    from bha.experiments.validate_report import write_outputs
    from bha.io import atomic_write_json

    with one_run(out, config, "validate", inputs):
        result = validation(quick=config["quick"], seed=config["seed"], out=Path(out), **options)
        result = {**result, "inputs": record} if record else result
        atomic_write_json(Path(out) / f"{config['validation']}_{config['plant']}.json", result)
        write_outputs(Path(out), config, result)
    return result
