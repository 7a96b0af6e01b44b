"""Matching parameters theta* of the adaptive controller (Assumption 3, eqs. theta2, theta3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.control.design import Design


class MatchingError(ValueError):
    """A_m - A is not reachable through B: no theta_1 with A + B Lambda theta_1 = A_m exists."""


@dataclass(frozen=True)
class MatchingParameters:
    """theta_k with A + B Lambda theta_1 = A_m, Lambda theta_2 = Theta, Lambda theta_3 = -Xi and,
    for the default law, whose first regressor is x - r: B Lambda (theta_4 - theta_1) = B_r.

    Attributes
    ----------
    blocks : tuple of ndarray
        (theta_1 (m, n), theta_2 (m, n), theta_3 (m, p)[, theta_4 (m, n)]).
    """

    blocks: tuple[np.ndarray, ...]

    def stacked(self) -> np.ndarray:
        """[theta_1 theta_2 theta_3 (theta_4)], shape (m, q)."""
        return np.hstack(self.blocks)


def matching_parameters(design: Design, a: np.ndarray, lam: np.ndarray, xi: np.ndarray) -> MatchingParameters:
    """theta* for plant matrices (A, Lambda, Xi) - true ones, or estimates for theta(0).

    Parameters
    ----------
    design : Design
    a : ndarray, shape (n, n)
    lam : ndarray, shape (m, m)
        Diagonal, invertible.
    xi : ndarray, shape (m, p)

    Raises
    ------
    MatchingError
        When A_m - A is not in the range of B (Assumption 3 fails).
    """
    b = design.b
    b_lam = b @ lam
    theta1 = np.linalg.pinv(b_lam) @ (design.a_m - a)
    resid = float(np.linalg.norm(a + b_lam @ theta1 - design.a_m))
    if resid > 1e-9 * max(1.0, float(np.linalg.norm(design.a_m))):
        raise MatchingError(f"A + B Lambda theta_1 = A_m has no solution (residual {resid:.3g})")
    lam_inv = np.linalg.inv(lam)
    blocks = [theta1, lam_inv @ design.theta, -lam_inv @ xi]
    if design.law == "default":
        # u = theta_1 (x - r) + ... + theta_4 r: theta_4 carries theta_1 r plus the command's own gain.
        blocks.append(lam_inv @ np.linalg.pinv(b) @ design.b_r + theta1)
    return MatchingParameters(tuple(blocks))
