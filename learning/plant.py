"""The plant interface: what a learner needs from any robot, real or simulated.

Both the constant-curvature plant and the MuJoCo twin satisfy :class:`Plant` structurally (no
inheritance needed). A learner cannot tell them apart except by how they behave.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class Observation:
    """What the plant reports after a command.

    Attributes:
        q: (m,) measured actuator lengths [m] (may be noisy, may differ from the command).
        x: (3,) measured effector position [m].
        t: plant time [s] at the observation.
        saturated: True when the command was outside what the plant can execute (projected,
            clipped or saturated); an execution failure in the making.
        extra: plant-specific diagnostics (true lengths, pressures, ...); never needed to learn.
    """

    q: NDArray[np.float64]
    x: NDArray[np.float64]
    t: float
    saturated: bool = False
    extra: dict[str, NDArray[np.float64]] = field(default_factory=dict)


@runtime_checkable
class Plant(Protocol):
    """A robot the learner can command in posture space.

    Attributes:
        sample_period: time between two samples [s] (0.2 s = 5 Hz on the BHA, Sec. IV-A).
        q_home: (m,) home posture [m].
    """

    sample_period: float
    q_home: NDArray[np.float64]

    def reset(self) -> Observation:
        """Return to the home posture (at equilibrium) and observe."""
        ...

    def step(self, q_star: ArrayLike) -> Observation:
        """Command posture q_star (m,) [m], advance one sample period, observe."""
        ...

    def settle(self, q_star: ArrayLike, seconds: float = 20.0) -> Observation:
        """Command q_star and hold it for ``seconds`` (Sec. II-B: 20 s to equilibrium), observe."""
        ...
