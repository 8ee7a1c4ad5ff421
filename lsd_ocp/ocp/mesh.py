"""Error-controlled mesh of the transient OCP (issue 18): error estimate and refinement.

The collocation solution is a piecewise polynomial ``Z(s)`` (degree ``d`` on each interval,
through the node and the ``d`` collocation points) with the rate controls ``w_k`` constant on
each interval.  It satisfies the dynamics exactly at the collocation points only; between
them its residual ``r(s) = Z'(s) - f(Z(s), w_k, kappa(s)) / z_scale`` (scaled states per
metre) is what the mesh leaves unresolved, and likewise the path constraints (power, track
edges) are imposed at the collocation points only.

:func:`interval_errors` turns this into an estimated **lap-time error**, by the first-order
sensitivity of the optimal lap time to a perturbation of the dynamics (the dual-weighted
residual; Becker & Rannacher; cf. Betts, *Practical Methods for Optimal Control*, Sec 4.7 and
Patterson & Rao's GPOPS-II, which use the same residual without the dual weights):

* the defect multipliers of interval ``k`` sum to ``h_k`` times the mean costate ``p_k`` of
  the scaled states (the density of :mod:`lsd_ocp.ocp.warm`), the path multipliers likewise
  to ``h_k mu_k``;
* the signed contribution of interval ``k`` is ``e_k = T_nom sum_i p_ik int_k r_i ds +
  (t_k^(test) - t_k)``, the integral by the ``d + 1``-point Gauss-Legendre rule on the
  interval (points between the Radau points), the last term the difference of the interval's
  time ``int Sf ds`` by that rule and by the collocation quadrature; the path constraints add
  ``c_k = T_nom sum_c |mu_ck| int_k max(0, c - c_max) ds`` (a violation only costs);
* the estimated lap-time error is ``|sum_k e_k| + sum_k c_k``: the interval contributions
  cancel (the residual of one state is largely balanced by another's), and summing their
  absolute values instead over-estimates 30-90x on the 90-degree bend (measured against
  uniform meshes of 8 to 0.5 m);
* the refinement indicator of interval ``k`` is ``eta_k = |e_k| + c_k``.

On a coarse mesh the linearisation behind the estimate is poor (the bend at 8 m: 3.6e-4 s
estimated, 2.5e-3 s true; Brands Hatch at 24 m: 6e-3 s against about 0.19 s), so
:func:`lsd_ocp.ocp.strategy.solve_lap` takes the larger of this estimate and the lap-time
change from the previous mesh, never accepts the first mesh, and checks a candidate on the
mesh with every interval halved: the halved mesh is accepted when it changed the lap time by
less than the tolerance (step doubling), else the refinement goes on from it.

:func:`refine_edges` marks the intervals with the largest indicators that together hold
:data:`MARK_FRACTION` of their sum (Doerfler marking) and splits each into 2 to
:data:`MAX_SPLIT` parts, by how far its indicator stands above the smallest marked one,
assuming ``eta ~ h^ORDER``; it merges neighbouring pairs whose indicators are far below the
mean (:data:`MERGE_FRACTION`), within the coarsest step.  The mesh becomes non-uniform in
``s``.  Nothing is solved here (:func:`lsd_ocp.ocp.strategy.solve_lap` drives the stages).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lsd_ocp.ocp.problem import point_parameters

__all__ = ["MARK_FRACTION", "MAX_SPLIT", "MERGE_FRACTION", "MIN_STEP", "ORDER", "MeshError",
           "interval_errors", "refine_edges"]

#: Assumed order of the interval indicator in the step, ``eta_k ~ h_k^ORDER`` (a smooth
#: solution gives ``d + 1``; corners, active constraints and the clutch's stick-slip kinks
#: less, so 3 is the conservative choice for degree 3).
ORDER = 3.0

#: At most this many parts per interval and stage.
MAX_SPLIT = 4

#: No refinement makes an interval shorter than this [m] (the lane change's stick-slip points
#: drew the splits down to 0.01 m without it).
MIN_STEP = 0.1

#: The marked intervals hold this fraction of the indicators' sum.
MARK_FRACTION = 0.8

#: A pair of unmarked neighbours is merged when their indicators together are below this
#: fraction of the mean indicator.
MERGE_FRACTION = 0.01


@dataclass(frozen=True)
class MeshError:
    """Estimated lap-time error of one solution (:func:`interval_errors`).

    Attributes
    ----------
    edges : numpy.ndarray
        (N+1,) interval edges [m].
    eta : numpy.ndarray
        (N,) refinement indicator of each interval, ``|e_k| + c_k`` [s].
    total : float
        Estimated lap-time error ``|sum e_k| + sum c_k`` [s].
    dynamics, path, quadrature : numpy.ndarray
        (N,) the parts [s]: the costate-weighted dynamics residual and the time quadrature
        difference (signed; ``e_k`` is their sum), the multiplier-weighted path-constraint
        violation between the collocation points (``c_k``).
    """

    edges: np.ndarray
    eta: np.ndarray
    total: float
    dynamics: np.ndarray
    path: np.ndarray
    quadrature: np.ndarray


def _lagrange(nodes: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and derivatives (len(x), len(nodes)) of the Lagrange basis through ``nodes``."""
    n = nodes.size
    V = np.zeros((x.size, n))
    dV = np.zeros((x.size, n))
    for r in range(n):
        others = np.delete(nodes, r)
        c = np.poly(others) / np.prod(nodes[r] - others)
        V[:, r] = np.polyval(c, x)
        dV[:, r] = np.polyval(np.polyder(c), x)
    return V, dV


def interval_errors(problem: Any, v: np.ndarray, lam_g: np.ndarray, track: Any) -> MeshError:
    """Estimated lap-time error of each interval of a solution (module docstring).

    Parameters
    ----------
    problem : OcpProblem
        The solved problem (any mesh).
    v, lam_g : numpy.ndarray
        Its solution (scaled decision vector) and constraint multipliers (IPOPT's ``lam_g``).
    track : Track
        The track (curvature and widths between the collocation points).

    Returns
    -------
    MeshError
    """
    model = problem.model
    col = problem.colloc
    d, N, nz = col.degree, problem.N, model.n_z
    edges = np.asarray(problem.s_nodes, dtype=float)
    h = np.diff(edges)
    zs = model.z_scale[:, None]
    Zn, Zc, W = (np.array(a, dtype=float) for a in problem.unpack(v))
    # test points: the (d+1)-point Gauss-Legendre rule on [0, 1], between the Radau points
    sig, om = np.polynomial.legendre.leggauss(d + 1)
    sig, om = 0.5 * (sig + 1.0), 0.5 * om
    M = sig.size
    V, dV = _lagrange(np.r_[0.0, col.tau], sig)  # (M, d+1)
    Zs = np.concatenate([(Zn[:, :N] / zs)[:, :, None],
                         (Zc / zs).reshape(nz, N, d)], axis=2)  # (nz, N, d+1) scaled
    Zt = np.einsum("knr,mr->knm", Zs, V)  # values at the test points
    dZt = np.einsum("knr,mr->knm", Zs, dV) / h[None, :, None]  # d/ds
    s_t = (edges[:-1, None] + h[:, None] * sig[None, :]).ravel()  # (N M,) interval-major
    Wt = np.repeat(W, M, axis=1)
    lay = model.parameters
    out = model.rhs.map(N * M)((Zt * zs[:, :, None]).reshape(nz, N * M), Wt,
                               track.kappa_at(s_t)[None, :],
                               point_parameters(lay, problem.model_parameters,
                                                track.friction_at(s_t)))
    f, Sf, path = (np.array(o, dtype=float) for o in out)
    res = (dZt.reshape(nz, N * M) - f / zs).reshape(nz, N, M)
    int_res = h[None, :] * (res @ om)  # (nz, N): int r ds per interval
    lg = np.asarray(lam_g, dtype=float)
    defect = lg[problem.g_blocks["defect"]].reshape(nz, N, d, order="F")
    p_mean = defect.sum(axis=2) / h[None, :]  # mean costate per interval
    T_nom = float(problem.parameter("nominal_time"))
    dyn = T_nom * np.sum(p_mean * int_res, axis=0)
    # path constraints between the collocation points
    n_path = path.shape[0]
    lam_p = lg[problem.g_blocks["path"]].reshape(n_path, N, d, order="F")
    mu_mean = np.abs(lam_p.sum(axis=2)) / h[None, :]
    wl, wr = track.width_left_at(s_t), track.width_right_at(s_t)
    viol = np.zeros_like(path)
    viol[0] = np.maximum(path[0] - 1.0, 0.0)
    for c in range(1, n_path):
        viol[c] = np.maximum(path[c] - wr, 0.0) + np.maximum(-wl - path[c], 0.0)
    int_viol = h[None, :] * (viol.reshape(n_path, N, M) @ om)
    pth = T_nom * np.sum(mu_mean * int_viol, axis=0)
    # time of each interval by the test rule and by the collocation quadrature
    Sf_c = np.array(model.rhs.map(N * d)(
        Zc, np.repeat(W, d, axis=1), track.kappa_at(problem.s_colloc.ravel())[None, :],
        point_parameters(lay, problem.model_parameters,
                         track.friction_at(problem.s_colloc.ravel())))[1],
        dtype=float).reshape(N, d)
    quad = h * (Sf.reshape(N, M) @ om) - h * (Sf_c @ col.B)
    e = dyn + quad
    return MeshError(edges=edges, eta=np.abs(e) + pth, total=float(abs(e.sum()) + pth.sum()),
                     dynamics=dyn, path=pth, quadrature=quad)


def refine_edges(edges: np.ndarray, eta: np.ndarray, *, max_step: float,
                 kappa: Any = None, max_turn: float | None = None,
                 min_step: float = MIN_STEP) -> np.ndarray:
    """The next mesh: the intervals with the largest indicators split, pairs with the smallest
    merged (module docstring).

    Parameters
    ----------
    edges : numpy.ndarray
        (N+1,) current interval edges [m].
    eta : numpy.ndarray
        (N,) refinement indicator of each interval [s] (:func:`interval_errors`).
    max_step : float
        No merged interval longer than this [m] (the coarsest mesh's step).
    kappa : callable, optional
        Curvature ``kappa(s)`` [1/m]; with ``max_turn`` [rad], an interval that turns the
        heading by more (``max |kappa| h``) is split as well.
    min_step : float
        No part shorter than this [m] (:data:`MIN_STEP`).

    Returns
    -------
    numpy.ndarray
        The new edges (N'+1,), the old ones that stay plus the split points.
    """
    edges = np.asarray(edges, dtype=float)
    eta = np.maximum(np.asarray(eta, dtype=float), 0.0)
    h = np.diff(edges)
    N = h.size
    order = np.argsort(-eta, kind="stable")
    cum = np.cumsum(eta[order])
    total = float(cum[-1]) if N else 0.0
    marked = np.zeros(N, dtype=bool)
    if total > 0.0:
        n_mark = int(np.searchsorted(cum, MARK_FRACTION * total) + 1)
        marked[order[:n_mark]] = True
    parts = np.ones(N)
    if marked.any():
        floor = float(eta[marked].min())
        parts[marked] = 2.0 * np.maximum(eta[marked] / floor, 1.0) ** (1.0 / ORDER)
        parts = np.ceil(parts - 1e-12)
    if kappa is not None and max_turn is not None:
        probe = edges[:-1, None] + h[:, None] * np.linspace(0.0, 1.0, 5)[None, :]
        turn = np.max(np.abs(kappa(probe.ravel())).reshape(probe.shape), axis=1) * h
        parts = np.maximum(parts, np.ceil(turn / max_turn - 1e-12))
    parts = np.clip(parts, 1, MAX_SPLIT)
    parts = np.maximum(np.minimum(parts, np.floor(h / min_step + 1e-9)), 1).astype(int)
    small = MERGE_FRACTION * (total / max(N, 1))
    out = [edges[0]]
    k = 0
    while k < N:
        if (k + 1 < N and parts[k] == 1 and parts[k + 1] == 1
                and eta[k] + eta[k + 1] <= small
                and h[k] + h[k + 1] <= max_step * (1.0 + 1e-9)):
            out.append(edges[k + 2])
            k += 2
            continue
        n = parts[k]
        out.extend(edges[k] + h[k] * np.arange(1, n + 1) / n)
        k += 1
    new = np.asarray(out)
    new[-1] = edges[-1]
    if new.size < 3:  # at least two intervals
        new = np.array([edges[0], 0.5 * (edges[0] + edges[-1]), edges[-1]])
    return new
