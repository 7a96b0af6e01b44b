"""Gain design of the graph reference model (Theorem 1, eq. (P)) with every condition checked.

The design takes the reference-model data (A_m, B, Q0, Q, c) and the graph and returns
R, Theta = c B^T R^-1 and P, together with a list of :class:`Check` objects that say which
condition of the theory holds and by how much.  :func:`design_gains` raises
:class:`DesignError` when a required condition fails.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarm.control.linalg import max_real_eig, min_eig, solve_lyapunov
from swarm.control.lmi import search_p_lmi
from swarm.graph import Graph

Law = Literal["paper", "default"]
PSD_TOL = 1e-9


@dataclass(frozen=True)
class Check:
    """One condition of the theory, evaluated.

    Attributes
    ----------
    name : str
        What is checked, in words.
    key : str
        The scenario key the condition is about.
    passed : bool
        Whether the condition holds.
    value : float
        The measured quantity (e.g. a smallest eigenvalue).
    requirement : str
        The condition the value must meet, e.g. ``"> 0"``.
    required : bool
        False for conditions that are only reported for the chosen law.
    """

    name: str
    key: str
    passed: bool
    value: float
    requirement: str
    required: bool = True

    def describe(self) -> str:
        """One line: status, name, measured value and requirement."""
        status = "ok  " if self.passed else ("FAIL" if self.required else "note")
        return f"[{status}] {self.name} ({self.key}): {self.value:.6g} {self.requirement}"


class DesignError(ValueError):
    """A required design condition fails; ``checks`` holds every evaluated condition."""

    def __init__(self, checks: list[Check]):
        self.checks = checks
        failed = [c for c in checks if c.required and not c.passed]
        super().__init__("design conditions fail:\n" + "\n".join("  " + c.describe() for c in failed))


@dataclass(frozen=True)
class Design:
    """The gains of the graph reference model and the checks behind them.

    Attributes
    ----------
    a_m : ndarray, shape (n, n)
        Reference-model state matrix (Hurwitz).
    b : ndarray, shape (n, m)
        Known input matrix.
    r_mat : ndarray, shape (n, n)
        Solution R of A_m^T R + R A_m - 2 B B^T + Q0 = 0.
    theta : ndarray, shape (m, n)
        Coupling gain Theta = c B^T R^-1.
    p_mat : ndarray, shape (n, n)
        Lyapunov matrix P of eq. (P).
    q_mat : ndarray, shape (n, n)
        Q = -(A_m^T P + P A_m) actually used (differs from the requested Q when the LMI was solved).
    c : float
        Coupling scale c.
    lambda2 : float
        Algebraic connectivity of the design graph.
    b_r : ndarray, shape (n, n)
        Reference-command input matrix: -A_m for the default law, zeros for the paper law.
    law : {"paper", "default"}
        The control law the design is for.
    p_from_lmi : bool
        True when P came from the LMI search of Remark 3.
    checks : tuple of Check
        Every evaluated condition.
    """

    a_m: np.ndarray
    b: np.ndarray
    r_mat: np.ndarray
    theta: np.ndarray
    p_mat: np.ndarray
    q_mat: np.ndarray
    c: float
    lambda2: float
    b_r: np.ndarray
    law: Law
    p_from_lmi: bool
    checks: tuple[Check, ...]

    def report(self) -> str:
        """Human-readable summary of gains and checks."""
        lines = [f"law: {self.law}", f"lambda2 = {self.lambda2:.6g}, c = {self.c:.6g}"]
        for name, mat in (("R", self.r_mat), ("Theta", self.theta), ("P", self.p_mat), ("Q", self.q_mat)):
            lines.append(f"{name} =\n{np.array2string(mat, precision=5, suppress_small=True)}")
        if self.p_from_lmi:
            lines.append("P from the LMI of Remark 3 (the Lyapunov solution for the given Q failed eq. (P b))")
        lines += [c.describe() for c in self.checks]
        return "\n".join(lines)


def design_gains(
    a_m: np.ndarray,
    b: np.ndarray,
    q0: np.ndarray,
    q: np.ndarray,
    graph: Graph,
    c: float | None,
    law: Law,
) -> Design:
    """Design R, Theta and P and check every condition of Theorems 1 and 2.

    Parameters
    ----------
    a_m : ndarray, shape (n, n)
        Reference-model matrix, must be Hurwitz.
    b : ndarray, shape (n, m)
        Input matrix, must have full column rank.
    q0 : ndarray, shape (n, n)
        Q0 of the matching equation; R > 0 needs Q0 > 2 B B^T in effect.
    q : ndarray, shape (n, n)
        Q of eq. (P a).
    graph : Graph
        Design communication graph; must be connected.
    c : float or None
        Coupling scale; None means c = 1 / lambda2.
    law : {"paper", "default"}
        ``paper`` requires c >= 1/lambda2 (Theorem 1); ``default`` adds the reference command
        B_r = -A_m, which must lie in the range of B.

    Returns
    -------
    Design

    Raises
    ------
    DesignError
        When a required condition fails; the message names each failed condition and its value.
    """
    n, m = b.shape
    checks: list[Check] = []

    def add(name: str, key: str, value: float, ok: bool, req: str, required: bool = True) -> None:
        checks.append(Check(name, key, bool(ok), float(value), req, required))

    hurwitz = max_real_eig(a_m)
    add("A_m is Hurwitz: max Re eig(A_m)", "reference.A_m", hurwitz, hurwitz < 0, "< 0")
    rank = int(np.linalg.matrix_rank(b))
    add("B has full column rank: rank(B)", "plant.B", rank, rank == m, f"== {m}")
    add("Q0 is positive definite: min eig(Q0)", "reference.Q0", min_eig(q0), min_eig(q0) > 0, "> 0")
    add("Q is positive definite: min eig(Q)", "reference.Q", min_eig(q), min_eig(q) > 0, "> 0")
    lam2 = graph.algebraic_connectivity()
    add("graph is connected: lambda2(L)", "graph.edges", lam2, graph.is_connected() and lam2 > 1e-12, "> 0")
    if any(not ch.passed for ch in checks):
        raise DesignError(checks)

    gap = min_eig(q0 - 2.0 * b @ b.T)
    add("Q0 - 2 B B^T (R > 0 needs it positive): min eig", "reference.Q0", gap, gap > 0, "> 0", required=False)
    r_mat = solve_lyapunov(a_m, 2.0 * b @ b.T - q0)
    r_min = min_eig(r_mat)
    add("R of A_m^T R + R A_m - 2BB^T + Q0 = 0 is positive definite: min eig(R)", "reference.Q0", r_min, r_min > 0, "> 0")
    if r_min <= 0:
        raise DesignError(checks)

    c_val = 1.0 / lam2 if c is None else float(c)
    add("c > 0", "reference.c", c_val, c_val > 0, "> 0")
    add(
        "c >= 1/lambda2 (Theorem 1)",
        "reference.c",
        c_val * lam2,
        c_val * lam2 >= 1.0 - 1e-12,
        ">= 1 (c * lambda2)",
        required=(law == "paper"),
    )
    r_inv = np.linalg.inv(r_mat)
    theta = c_val * b.T @ r_inv

    p_mat = solve_lyapunov(a_m, -q)
    m_mat = r_inv @ b @ b.T
    cond_b = min_eig(m_mat @ p_mat + p_mat @ m_mat.T)
    from_lmi = False
    if cond_b < -PSD_TOL:
        found = search_p_lmi(a_m, m_mat)
        if found is not None:
            p_mat, from_lmi = found, True
            cond_b = min_eig(m_mat @ p_mat + p_mat @ m_mat.T)
    q_used = -(a_m.T @ p_mat + p_mat @ a_m)
    q_used = 0.5 * (q_used + q_used.T)
    add("P is positive definite: min eig(P)", "reference.Q", min_eig(p_mat), min_eig(p_mat) > 0, "> 0")
    add(
        "eq. (P b): R^-1 B B^T P + P B B^T R^-1 >= 0: min eig" + (" (P from LMI)" if from_lmi else ""),
        "reference.Q",
        cond_b,
        cond_b >= -PSD_TOL,
        ">= 0",
    )

    lap = graph.laplacian()
    ref_matrix = np.kron(np.eye(lap.shape[0]), a_m) - np.kron(lap, b @ theta)
    ref_stab = max_real_eig(ref_matrix)
    add("reference model I(x)A_m - L(x)B Theta is Hurwitz: max Re eig", "reference", ref_stab, ref_stab < 0, "< 0")

    if law == "default":
        b_r = -a_m
        resid = float(np.linalg.norm(b_r - b @ np.linalg.pinv(b) @ b_r))
        add("reference command B_r = -A_m lies in range(B): residual", "reference.A_m", resid, resid < 1e-9, "< 1e-9")
    else:
        b_r = np.zeros((n, n))

    if any(ch.required and not ch.passed for ch in checks):
        raise DesignError(checks)
    return Design(
        a_m=a_m, b=b, r_mat=r_mat, theta=theta, p_mat=p_mat, q_mat=q_used, c=c_val, lambda2=lam2,
        b_r=b_r, law=law, p_from_lmi=from_lmi, checks=tuple(checks),
    )


def reference_equilibrium(design: Design, graph: Graph, targets: np.ndarray) -> np.ndarray:
    """Equilibrium of the unfiltered graph reference model.

    Solves 0 = (I(x)A_m - L(x)B Theta) z - (I(x)B Theta) Delta* + (I(x)B_r) x* with
    Delta*_i = sum_j (x*_j - x*_i).

    Parameters
    ----------
    design : Design
    graph : Graph
    targets : ndarray, shape (M, n)
        Formation targets x*_i in ``graph.agent_ids`` order (m).

    Returns
    -------
    ndarray, shape (M, n)
        The reference-model equilibrium (m): x* for the default law, a shrunken
        formation for the paper law.
    """
    lap = graph.laplacian()
    big_m = lap.shape[0]
    n = design.a_m.shape[0]
    bt = design.b @ design.theta
    mat = np.kron(np.eye(big_m), design.a_m) - np.kron(lap, bt)
    delta_star = -(lap @ targets)
    forcing = -(delta_star @ bt.T) + targets @ design.b_r.T
    return np.linalg.solve(mat, -forcing.reshape(-1)).reshape(big_m, n)
