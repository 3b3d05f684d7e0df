"""The walls' long-memory viscoelasticity: a Prony series (Kelvin-Voigt chain) fitted to the power-law
creep of polyamide.

Creep compliance relative to the compliance at the reference time t_ref (the 20 s of a Table I hold, at
which the walls' stiffness is calibrated)::

    J(t) / J(t_ref) = (t / t_ref)^n                      a power law, as polyamide creeps (twin_params.ViscoParams)
    J(t) / J(t_ref) ~ J_e + sum_i J_i (1 - exp(-t / tau_i))   the chain: an elastic spring in series with
                                                          one spring-damper (Kelvin-Voigt) branch per tau_i

The weights J_e, J_i >= 0 are the non-negative least-squares fit, in relative error, at log-spaced times
over ``fit_range_s``, rescaled so that the chain's compliance at t_ref is exactly 1. In the model every
link's wall spring gets stiffness k / J_e and branch i, at mid-segment, k / J_i with damping
tau_i k / J_i (bha.twin.model_builder), so a Table I hold sees the calibrated stiffness k and five
hours see the polyamide's creep.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls


@functools.lru_cache(maxsize=32)
def prony(exponent: float, reference_s: float, times_s: tuple[float, ...], fit_range_s: tuple[float, float]) -> tuple[float, tuple[float, ...]]:
    """(J_e, (J_1, ...)) of the chain for the power law t^exponent (module docstring)."""
    if not (0.0 <= exponent < 0.5) or reference_s <= 0 or not times_s or min(times_s) <= 0:
        raise ValueError(f"visco: need 0 <= exponent < 0.5 and positive times, got n={exponent}, t_ref={reference_s}, tau={times_s}")
    t = np.logspace(np.log10(fit_range_s[0]), np.log10(fit_range_s[1]), 60)
    target = (t / reference_s) ** exponent
    tau = np.asarray(times_s, dtype=np.float64)
    basis = np.column_stack([np.ones_like(t), 1.0 - np.exp(-t[:, None] / tau[None, :])])
    w, _ = nnls(basis / target[:, None], np.ones_like(t))
    at_ref = float(np.concatenate([[1.0], 1.0 - np.exp(-reference_s / tau)]) @ w)
    w = w / at_ref
    return float(w[0]), tuple(float(x) for x in w[1:])


def compliance(t: NDArray[np.float64], elastic: float, branches: tuple[float, ...], times_s: tuple[float, ...]) -> NDArray[np.float64]:
    """J(t) / J(t_ref) of the chain at times t [s] under a constant load applied at t = 0."""
    t = np.asarray(t, dtype=np.float64)
    return elastic + (1.0 - np.exp(-t[..., None] / np.asarray(times_s))) @ np.asarray(branches)


def chain(visco) -> tuple[float, tuple[float, ...]]:  # noqa: ANN001 - twin_params.ViscoParams
    """:func:`prony` of a ViscoParams."""
    return prony(float(visco.exponent), float(visco.reference_s), tuple(visco.times_s), tuple(visco.fit_range_s))
