"""Primal-dual warm starts of the interior-point solve (mesh sequencing, locked -> optimal).

A primal guess alone is a poor start for IPOPT even when it is nearly optimal: IPOPT then
estimates the constraint multipliers by least squares, the Lagrangian Hessian built with them
is strongly indefinite, and the inertia correction adds a regularisation of order one to every
step, which turns Newton steps into short gradient steps (on the 0.5 m bend started from the
interpolated 2 m solution: 149 iterations with ``lg(rg)`` ~ 0, docs/ocp.md).  This module maps
the multipliers of a converged solve onto another problem so that IPOPT can start from the
whole primal-dual point at a small barrier parameter (:data:`WARM_START_OPTIONS`).

The mapping treats the multipliers as samples of continuous densities.  With the defect rows
``g = dZ/ds - f`` (scaled states) at collocation point ``j`` of an interval of length ``h``,
the defect multiplier approximates ``h B_j p(s)`` with the costate ``p(s)``; the path
multipliers and the bound multipliers of the collocation states and of the per-interval rates
carry the same factor ``h`` (quadrature weight; ``h_k`` of each interval on a
non-uniform mesh), while the continuity multipliers approximate
``p`` at the nodes and the boundary multipliers are point values.  Densities are interpolated
linearly in ``s`` (periodically on a closed circuit) and multiplied back by the target's
weights.  States are matched by name; the exactly locked axle's speed ``omega34``
(``omega12``) gives each driven wheel half its multiplier (its equation is the mean of the
two wheels' equations); states the source lacks (``T_mag``, lag states) get zero.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["WARM_START_OPTIONS", "transfer_multipliers"]

#: IPOPT options for a primal-dual warm start: start at a small barrier parameter and keep the
#: given point (IPOPT's default pushes of 1e-2 move a converged point back to the centre).
WARM_START_OPTIONS = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-8,
    "warm_start_bound_frac": 1e-8,
    "warm_start_slack_bound_push": 1e-8,
    "warm_start_slack_bound_frac": 1e-8,
    "warm_start_mult_bound_push": 1e-8,
}


def _state_map(src_names: tuple[str, ...], dst_names: tuple[str, ...]) -> list[tuple[int, float]]:
    """For each target state: (source index or -1, factor) for its multipliers."""
    out = []
    for name in dst_names:
        if name in src_names:
            out.append((src_names.index(name), 1.0))
            continue
        merged = [k for k, s in enumerate(src_names)
                  if s.startswith("omega") and len(s) == 7 and name in ("omega" + s[5],
                                                                        "omega" + s[6])]
        out.append((merged[0], 0.5) if merged else (-1, 0.0))
    return out


def _remap(rows: np.ndarray, mapping: list[tuple[int, float]]) -> np.ndarray:
    """Rows of the target state order from source rows (n_src, m)."""
    out = np.zeros((len(mapping), rows.shape[1]))
    for i, (k, f) in enumerate(mapping):
        if k >= 0:
            out[i] = f * rows[k]
    return out


def _interp(s_src: np.ndarray, vals: np.ndarray, s_dst: np.ndarray,
            period: float | None) -> np.ndarray:
    """Row-wise linear interpolation of ``vals`` (k, m) from ``s_src`` (m,) to ``s_dst``."""
    order = np.argsort(s_src, kind="stable")
    s_sorted, first = np.unique(s_src[order], return_index=True)
    v = vals[:, order][:, first]
    return np.vstack([np.interp(s_dst, s_sorted, row, period=period) for row in v])


def _steps(problem: Any) -> np.ndarray:
    """(N,) interval lengths [m] of a problem (``steps``; the scalar ``h`` of a uniform one)."""
    steps = getattr(problem, "steps", None)
    if steps is not None and np.size(steps) == problem.N:
        return np.asarray(steps, dtype=float)
    return np.full(problem.N, float(problem.h))


def transfer_multipliers(src: Any, lam_x: np.ndarray, lam_g: np.ndarray,
                         dst: Any) -> tuple[np.ndarray, np.ndarray]:
    """Multipliers of a solve of ``src`` mapped onto problem ``dst`` (module docstring).

    Parameters
    ----------
    src, dst : OcpProblem
        Problems on the same track (any meshes, any differential modes, same collocation
        scheme and degree).
    lam_x, lam_g : numpy.ndarray
        The source's bound and constraint multipliers (IPOPT's ``lam_x``, ``lam_g``).

    Returns
    -------
    lam_x, lam_g : numpy.ndarray
        Sized for ``dst``.
    """
    if src.colloc.degree != dst.colloc.degree or src.colloc.scheme != dst.colloc.scheme:
        raise ValueError("multipliers can only be transferred between problems with the same "
                         "collocation scheme and degree")
    ms, md = src.model, dst.model
    zmap = _state_map(ms.z_names, md.z_names)
    wmap = [(ms.w_names.index(n), 1.0) if n in ms.w_names else (-1, 0.0) for n in md.w_names]
    period = float(src.s_nodes[-1]) if src.closed else None
    Ns, Nd, d = src.N, dst.N, src.colloc.degree
    wq_s = np.tile(np.asarray(src.colloc.B, float), Ns)
    wq_d = np.tile(np.asarray(dst.colloc.B, float), Nd)
    sc_s, sc_d = src.s_colloc.ravel(), dst.s_colloc.ravel()
    mid_s = 0.5 * (src.s_nodes[1:] + src.s_nodes[:-1])
    mid_d = 0.5 * (dst.s_nodes[1:] + dst.s_nodes[:-1])
    h_s, h_d = _steps(src), _steps(dst)  # (N,) interval lengths: any (non-uniform) meshes

    def colloc_density(block: np.ndarray) -> np.ndarray:
        """(rows, N_dst d) target values from a source (rows, N_src d) block."""
        dens = block / (np.repeat(h_s, d) * wq_s)[None, :]
        return _interp(sc_s, dens, sc_d, period) * (np.repeat(h_d, d) * wq_d)[None, :]

    # constraint multipliers
    gs, gd = src.g_blocks, dst.g_blocks
    nzs = ms.n_z
    lg = np.asarray(lam_g, float)
    defect = _remap(lg[gs["defect"]].reshape(nzs, Ns * d, order="F"), zmap)
    cont = _remap(lg[gs["continuity"]].reshape(nzs, Ns, order="F"), zmap)
    path = lg[gs["path"]].reshape(-1, Ns * d, order="F")
    bnd = lg[gs["boundary"]]
    out_g = np.zeros(dst.n_constraints)
    out_g[gd["defect"]] = colloc_density(defect).ravel(order="F")
    out_g[gd["continuity"]] = _interp(src.s_nodes[1:], cont, dst.s_nodes[1:],
                                      period).ravel(order="F")
    out_g[gd["path"]] = colloc_density(path).ravel(order="F")
    if src.closed:  # z(L) - z(0): one row per state
        out_g[gd["boundary"]] = _remap(bnd[:, None], zmap).ravel()
    elif bnd.size == gd["boundary"].stop - gd["boundary"].start:  # the start's load residual
        out_g[gd["boundary"]] = bnd

    # bound multipliers: nodes (point values), collocation states (densities), rates (per h)
    lx = np.asarray(lam_x, float)
    i0, i1 = nzs * (Ns + 1), nzs * (Ns + 1) + nzs * Ns * d
    xn = _remap(lx[:i0].reshape(nzs, Ns + 1, order="F"), zmap)
    xc = _remap(lx[i0:i1].reshape(nzs, Ns * d, order="F"), zmap)
    xw = _remap(lx[i1:].reshape(ms.n_w, Ns, order="F"), wmap)
    out_xn = _interp(src.s_nodes, xn, dst.s_nodes, None)
    out_xc = colloc_density(xc)
    out_xw = _interp(mid_s, xw / h_s[None, :], mid_d, period) * h_d[None, :]
    out_x = np.concatenate([out_xn.ravel(order="F"), out_xc.ravel(order="F"),
                            out_xw.ravel(order="F")])
    # a multiplier may only push against a bound the target has at the same side
    out_x = np.where(out_x < 0, np.where(np.isfinite(dst.lbx), out_x, 0.0), out_x)
    out_x = np.where(out_x > 0, np.where(np.isfinite(dst.ubx), out_x, 0.0), out_x)
    return out_x, out_g
