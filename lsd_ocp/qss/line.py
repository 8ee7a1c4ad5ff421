"""Racing lines on a track's samples: the centreline and the minimum-curvature line.

:func:`min_curvature_line` is the sparse convex QP of the minimum-curvature line (the
transient OCP's ``qss_line`` guess, :mod:`lsd_ocp.ocp.guess`); :func:`racing_line` is the line
a QSS lap drives (``qss.line`` of a track file, ``lsd-ocp lap --line``): the offset ``n`` from
the centreline, the line's position, its **exact** curvature and its arc length, at the
centreline's samples (docs/tracks.md, "The QSS lap's line").

Conventions as :class:`lsd_ocp.track.Track`: ``n`` [m] positive to the right, curvature
positive in right-hand turns.  The line's curvature and arc length in terms of ``n(s)``
(``s`` the centreline distance, ``kappa`` the centreline's curvature, ``'`` = d/ds):

* heading relative to the centreline ``psi = atan2(n', 1 - n kappa)``;
* arc length ``ds_line / ds = sqrt((1 - n kappa)^2 + n'^2)``;
* curvature ``kappa_line = (kappa + psi') / (ds_line / ds)``;

the QP minimises the linearisation of the last, ``kappa + n'' + kappa^2 n``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lsd_ocp import interrupt

__all__ = ["LINES", "LINE_MARGIN", "RacingLine", "bounded_least_squares", "curvature_operator",
           "line_problem", "min_curvature_line", "racing_line"]

#: The lines a QSS lap can drive (``qss.line``, ``lsd-ocp lap --line``).
LINES = ("centreline", "min_curvature")


#: Distance [m] the minimum-curvature line keeps from the track edges (about half a car width
#: plus a little room, so that the transient guess's axle extremities are inside Eq 7.15-7.16,
#: and a QSS lap's car body stays on the road).
LINE_MARGIN = 1.2


def curvature_operator(kappa: np.ndarray, h: float, closed: bool) -> Any:
    """Sparse ``A`` with ``A n + kappa`` = the curvature of the line at offset ``n`` [1/m],
    linearised: ``n'' + kappa^2 n`` by central differences on the uniform step ``h`` [m]
    (periodic if ``closed``; an open track's end samples get no curvature from ``n``)."""
    import scipy.sparse as sp

    m = kappa.size
    main = np.full(m, -2.0)
    off = np.ones(m - 1)
    D2 = sp.diags([off, main, off], [-1, 0, 1], shape=(m, m), format="lil")
    if closed:
        D2[0, m - 1] = 1.0
        D2[m - 1, 0] = 1.0
    else:
        D2[0, :] = 0.0
        D2[m - 1, :] = 0.0
    return (D2.tocsr() / h**2 + sp.diags(kappa**2)).tocsr()


def bounded_least_squares(A: Any, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``argmin ||A x - b||^2`` subject to ``lo <= x <= hi`` for a sparse ``A`` (scipy), as a
    convex QP solved by IPOPT (exact constant Hessian ``2 A^T A``; objective divided by
    ``||b||^2`` so that it starts at order one).  Raises ``RuntimeError`` if IPOPT fails.

    With ``b = 0`` (a straight track: nothing to straighten) the objective's minimum, 0, is at
    ``x = clip(0, lo, hi)`` when ``A`` maps it to 0, and that point is returned without a
    solve (IPOPT stalls on a flat objective: ``Search_Direction_Becomes_Too_Small``)."""
    import casadi as ca

    x0 = np.clip(0.0, lo, hi)
    if not np.any(b) and not np.any(A @ x0):
        return np.asarray(x0, dtype=float)

    coo = A.tocoo()
    Ad = ca.DM(ca.Sparsity.triplet(A.shape[0], A.shape[1], coo.row.tolist(), coo.col.tolist()),
               coo.data.tolist())
    x = ca.MX.sym("x", A.shape[1])
    scale = max(float(b @ b), 1e-30)
    f = ca.sumsqr(ca.mtimes(Ad, x) - ca.DM(b)) / scale
    opts = {"print_time": False, "ipopt": {
        "print_level": 0, "sb": "yes", "tol": 1e-10, "hessian_constant": "yes",
        "mu_strategy": "adaptive", "max_iter": 500}}
    solver = ca.nlpsol("min_curvature_qp", "ipopt", {"x": x, "f": f}, opts)
    sol = solver(x0=x0, lbx=lo, ubx=hi)
    interrupt.check()  # CasADi swallows a Ctrl-C during the solve (lsd_ocp.interrupt)
    status = solver.stats().get("return_status", "unknown")
    if not solver.stats().get("success", False):
        raise RuntimeError(f"minimum-curvature line: IPOPT did not converge ({status})")
    return np.array(sol["x"], dtype=float).ravel()


def line_problem(track: Any, margin: float = LINE_MARGIN) -> tuple:
    """The bounded least squares behind :func:`min_curvature_line`: ``min ||A n + kappa||^2``
    with ``lo <= n <= hi`` on ``track``'s samples (a closed track without its repeated last
    sample).  Returns ``s, kappa, h, A, lo, hi`` (``h`` the mean step [m], ``A`` from
    :func:`curvature_operator`, ``lo``/``hi`` the edges less ``margin`` [m], never excluding
    the centreline)."""
    s = np.asarray(track.s, dtype=float)
    kap = np.asarray(track.kappa, dtype=float)
    closed = bool(track.closed)
    if closed:
        s, kap = s[:-1], kap[:-1]
    h = float(np.mean(np.diff(s))) if s.size > 1 else 1.0
    A = curvature_operator(kap, h, closed)
    lo = -np.asarray(track.width_left_at(s), dtype=float) + margin
    hi = np.asarray(track.width_right_at(s), dtype=float) - margin
    return s, kap, h, A, np.minimum(lo, 0.0), np.maximum(hi, 0.0)


def min_curvature_line(track: Any, margin: float = LINE_MARGIN) -> tuple[np.ndarray, ...]:
    """A minimum-curvature racing line on ``track``'s samples.

    Minimises ``sum (kappa + n'' + kappa^2 n)^2`` (the line's curvature, linearised in the
    offset ``n``; ``n`` + right, ``kappa`` + right-hand turn) subject to
    ``-w_left + margin <= n <= w_right - margin``: a bounded linear least-squares problem,
    periodic on a closed track.  It is a sparse convex QP (banded Hessian ``2 A^T A``), solved
    by IPOPT with MUMPS; the dense bounded-variable least squares used before took minutes on
    a full circuit (Norisring, 2 296 samples: not finished after 14 min; this: well under a
    second, docs/ocp.md).

    Returns
    -------
    n, psi, kappa_line, s_line : numpy.ndarray
        Offset [m], heading relative to the centreline [rad], the line's curvature [1/m] and
        its arc length [m] at the samples.
    """
    s, kap, h, A, lo, hi = line_problem(track, margin)
    closed = bool(track.closed)
    x = bounded_least_squares(A, -kap, lo, hi)
    n = np.clip(x, lo, hi)
    kap_line = A @ n + kap
    dn = np.gradient(n, s) if not closed else (np.roll(n, -1) - np.roll(n, 1)) / (2 * h)
    psi = np.arctan2(dn, 1.0 - n * kap)
    ds_line = np.hypot(1.0 - n * kap, dn)
    if closed:
        n, psi, kap_line, ds_line = (np.r_[a, a[0]] for a in (n, psi, kap_line, ds_line))
        s = np.r_[s, float(track.length)]
    s_line = np.r_[0.0, np.cumsum(0.5 * (ds_line[1:] + ds_line[:-1]) * np.diff(s))]
    return n, psi, kap_line, s_line


@dataclass(frozen=True)
class RacingLine:
    """A line driven along a track, at the centreline's samples.

    Attributes
    ----------
    kind : {"centreline", "min_curvature"}
        Which line.
    s : numpy.ndarray
        Centreline distance of the samples [m] (the track's ``s``).
    n : numpy.ndarray
        Lateral offset of the line from the centreline [m], positive to the right.
    x, y : numpy.ndarray
        The line's position in the track's frame [m] (:meth:`lsd_ocp.track.Track.to_xy`).
    kappa : numpy.ndarray
        The line's exact curvature [1/m], positive in right-hand turns.
    s_line : numpy.ndarray
        Arc length along the line [m], 0 at the first sample.
    margin : float
        Distance kept from the edges [m] (0 for the centreline).
    """

    kind: str
    s: np.ndarray
    n: np.ndarray
    x: np.ndarray
    y: np.ndarray
    kappa: np.ndarray
    s_line: np.ndarray
    margin: float

    @property
    def length(self) -> float:
        """Length of the line [m]."""
        return float(self.s_line[-1])


def line_geometry(track: Any, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exact curvature [1/m] and arc length [m] of the line at offset ``n`` [m] (one value
    per sample of ``track``; on a closed track the last sample repeats the first), by central
    differences on the track's uniform step (periodic on a closed track; one-sided at the ends
    of an open one).  Formulas: the module docstring."""
    s = np.asarray(track.s, dtype=float)
    kap = np.asarray(track.kappa, dtype=float)
    n = np.asarray(n, dtype=float)
    h = float(track.ds)
    closed = bool(track.closed)

    def deriv(f: np.ndarray) -> np.ndarray:
        if not closed:
            return np.gradient(f, h)
        g = f[:-1]
        d = (np.roll(g, -1) - np.roll(g, 1)) / (2.0 * h)
        return np.r_[d, d[0]]

    dn = deriv(n)
    a = 1.0 - n * kap
    psi = np.arctan2(dn, a)
    sigma = np.hypot(a, dn)
    kap_line = (kap + deriv(psi)) / sigma
    s_line = np.r_[0.0, np.cumsum(0.5 * (sigma[1:] + sigma[:-1]) * np.diff(s))]
    return kap_line, s_line


def racing_line(track: Any, kind: str = "centreline", margin: float = LINE_MARGIN) -> RacingLine:
    """The line ``kind`` (:data:`LINES`) on ``track`` (:class:`lsd_ocp.track.Track`).

    ``centreline``: ``n = 0``, the track's own curvature and distance.  ``min_curvature``:
    the offset of :func:`min_curvature_line` (``margin`` [m] from the edges), with the line's
    exact curvature and arc length (:func:`line_geometry`), not the QP's linearised ones.

    Raises
    ------
    ValueError
        An unknown ``kind``.
    RuntimeError
        IPOPT did not solve the QP.
    """
    if kind not in LINES:
        raise ValueError(f"expected one of {', '.join(LINES)}, got {kind!r}")
    s = np.asarray(track.s, dtype=float)
    if kind == "centreline":
        return RacingLine(kind=kind, s=s, n=np.zeros_like(s), x=np.asarray(track.x, dtype=float),
                          y=np.asarray(track.y, dtype=float),
                          kappa=np.asarray(track.kappa, dtype=float), s_line=s.copy(),
                          margin=0.0)
    n = min_curvature_line(track, margin)[0]
    kap_line, s_line = line_geometry(track, n)
    x, y = track.to_xy(s, n)
    return RacingLine(kind=kind, s=s, n=n, x=np.asarray(x), y=np.asarray(y), kappa=kap_line,
                      s_line=s_line, margin=float(margin))
