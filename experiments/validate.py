"""Validate a plant against the paper's measurements (`bha validate NAME --plant cc|twin`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Callable

import numpy as np

from bha_twin.calibration import Fig3Protocol, calibrate_effector_offset, fig3_postures
from bha_twin.geometry import BHAGeometry
from bha_twin.io import atomic_write_json
from bha_twin.kinematics import forward
from experiments.output import print_result


def cc_fig3(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict[str, Any]:
    """Fig. 3 on the CC model: effector spread for lengths ~ N(0.225 m, 5 mm)."""
    protocol = Fig3Protocol(n_postures=2_000 if quick else 20_000)
    geometry = BHAGeometry()
    x = forward(fig3_postures(protocol, np.random.default_rng(seed)), geometry)
    std = x.std(axis=0)
    result = {
        "std_cm": (100 * std).round(3).tolist(),
        "paper_std_cm": [round(100 * s, 6) for s in protocol.paper_std],
        "rel_error": ((std - np.array(protocol.paper_std)) / np.array(protocol.paper_std)).round(4).tolist(),
        "n_postures": protocol.n_postures,
        "seed": seed,
        "effector_offset_m": geometry.effector_offset,
        "calibrated_effector_offset_m": round(calibrate_effector_offset(geometry, protocol, seed), 4),
    }
    if out is not None:
        _plot_fig3(x, out / "fig3_cc.png")
    return result


def _plot_fig3(x: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.scatter(100 * x[:200, 0], 100 * x[:200, 2], s=6)
    ax.set_xlabel("x1 [cm]")
    ax.set_ylabel("x3 [cm]")
    ax.set_title("Fig. 3: effector for lengths ~ N(0.225 m, 5 mm)")
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


CC_VALIDATIONS: dict[str, Callable[..., dict[str, Any]]] = {"fig3": cc_fig3}


def validations(plant: str) -> dict[str, Callable[..., dict[str, Any]]]:
    if plant == "cc":
        return CC_VALIDATIONS
    if plant == "twin":
        from experiments.twin_validation import VALIDATIONS

        return VALIDATIONS
    raise ValueError(f"--plant: unknown plant {plant!r}; choose cc or twin")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", help="fig3 (cc, twin); table1, settling, repeatability, dyn-vs-kin (twin)")
    parser.add_argument("--plant", choices=("cc", "twin"), default="twin")
    parser.add_argument("--quick", action="store_true", help="small, fast version (for tests)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="folder for the plot and result json")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    table = validations(args.plant)
    if args.name not in table:
        raise ValueError(f"validation {args.name!r} does not exist for plant {args.plant!r}; choose one of {', '.join(table)}")
    result = table[args.name](quick=args.quick, seed=args.seed, out=args.out)
    if args.out is not None:
        atomic_write_json(args.out / f"{args.name}_{args.plant}.json", result)
    print_result(result, args.json)
    return 0
