"""The planner's own vehicle model: a 2D point mass with double-integrator dynamics.

The planner never imports the simulator (STYLE section 1): this is its approximation
of a quadrotor under a velocity PID, as in the paper (Eq. 3, A = [[0, 1], [0, 0]],
B = [0, 1]), per vehicle and per horizontal axis:

    dv = u dt + dxi,  dp = v dt

discretised by semi-implicit Euler (v first, then p with the new v), exactly as the
kernels roll it out. ``transition_matrices`` gives the discrete (A_d, B_d) of one axis,
which the LQR test and the docs use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PointMassModel:
    """Discrete-time double integrator of one horizontal axis."""

    dt_s: float
    """Rollout step [s]."""

    def __post_init__(self) -> None:
        if not self.dt_s > 0.0:
            raise ValueError("dt_s must be positive")

    def transition_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A_d, B_d) with x = (p, v) and x' = A_d x + B_d (u dt + dxi).

        Returns:
            A_d (2, 2) and B_d (2, 1).
        """
        dt = self.dt_s
        a_d = np.array([[1.0, dt], [0.0, 1.0]])
        b_d = np.array([[dt], [1.0]])
        return a_d, b_d
