"""Collocation coefficients (Gauss-Legendre and Radau IIA) of any degree.

On an interval ``[s_k, s_k + h]`` the state is the Lagrange polynomial through the interval
start ``Z_0`` and the ``d`` collocation points ``Z_1..Z_d`` at ``s_k + tau_j h``.  Then

* derivative at collocation point ``j``: ``dZ/ds (tau_j) = sum_r C[r, j] Z_r / h``;
* value at the interval end: ``Z(1) = sum_r D[r] Z_r``;
* quadrature: ``int_0^1 f ds' ~ sum_j B[j] f(tau_j)``.

The coefficients come from ``casadi.collocation_points`` / ``casadi.collocation_coeff``.
Radau IIA (``tau_d = 1``) is L-stable (order 2d - 1), which suits the stiff wheel-slip
dynamics; Gauss-Legendre is A-stable of order 2d.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["Collocation", "collocation"]


@dataclass(frozen=True)
class Collocation:
    """Coefficients of one collocation scheme.

    Attributes
    ----------
    scheme : str
        ``"radau"`` or ``"legendre"``.
    degree : int
        Number of collocation points ``d``.
    tau : numpy.ndarray
        (d,) collocation points in (0, 1].
    C : numpy.ndarray
        (d+1, d) derivative matrix.
    D : numpy.ndarray
        (d+1,) continuity (end-value) coefficients.
    B : numpy.ndarray
        (d,) quadrature weights (sum 1).
    """

    scheme: str
    degree: int
    tau: np.ndarray
    C: np.ndarray
    D: np.ndarray
    B: np.ndarray


def collocation(degree: int = 3, scheme: str = "radau") -> Collocation:
    """Coefficients of the ``degree``-point ``scheme`` (``"radau"`` or ``"legendre"``)."""
    if scheme not in ("radau", "legendre"):
        raise ValueError(f"scheme must be 'radau' or 'legendre', got {scheme!r}")
    if int(degree) != degree or degree < 1:
        raise ValueError(f"degree must be a positive integer, got {degree!r}")
    tau = ca.collocation_points(int(degree), scheme)
    C, D, _ = ca.collocation_coeff(tau)
    t = np.asarray(tau, dtype=float)
    # Quadrature weights of the interpolant through the collocation points (exact for degree
    # d - 1 by construction, 2d - 2 for Radau and 2d - 1 for Legendre by the choice of points).
    # casadi.collocation_coeff's B integrates the Lagrange basis including tau = 0, which is
    # not a quadrature rule for Radau with d = 1 (it returns 0.5).
    k = np.arange(t.size)
    B = np.linalg.solve(t[None, :] ** k[:, None], 1.0 / (k + 1.0))
    return Collocation(
        scheme=scheme,
        degree=int(degree),
        tau=t,
        C=np.array(C, dtype=float),
        D=np.array(D, dtype=float).ravel(),
        B=B,
    )
