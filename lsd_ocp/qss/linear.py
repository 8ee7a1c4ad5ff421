"""Linearisation of the 7-DOF model at trimmed QSS points, stability and agility metrics
(thesis Sec 6.3, Eq 6.8-6.33, App. E).

* :func:`build_linearisation` differentiates the vehicle Function exactly (CasADi AD) at fixed
  longitudinal speed U: the 6 states ``X = [V, r, omega1..4]`` (Eq 6.8-6.10, plus any
  differential states of a dynamic diff model), with ``A = d Xdot / d X`` and
  ``B = d Xdot / d u`` where ``u = [delta, throttle, brake, diff inputs]`` are the model's own
  inputs.  The load-transfer accelerations ``a_lt`` are held at their trimmed values (the
  quasi-static loads are not states of Eq 6.8-6.10).
* Deviation from the thesis, on purpose: App. E takes the wheel drive torques T3, T4 and the
  axle brake torques as inputs, frozen at the trim.  Here the drive torques follow from the
  model (engine torque curve, engine inertia coupling of the driven axle, the differential's
  locking law T_bias(dw)), so the differential's reaction to a wheel-speed difference is part
  of A.  Only the steer column of B enters the metrics (B_tf of Eq 6.28), so the choice of the
  other inputs does not change them.  ``tests/test_linear.py`` checks A against App. E's
  closed form where the two descriptions coincide (open diff, closed throttle).
* :func:`dominant_eig`: largest real part of the eigenvalues of A (Eq 6.24).
* :func:`yaw_bandwidth`: Sec 6.3.3's agility metric, the frequency [Hz] at which the steer ->
  yaw-rate gain |H(j 2 pi f)| (Eq 6.27-6.31, in rad/s per rad of road-wheel steer) falls through
  the *absolute* level 1/sqrt(2) rad/s/rad (not a -3 dB point relative to |H(0)|): the lowest
  frequency of the grid at which |H| passes from at or above the level to below it, found on a
  log frequency grid and refined by bisection in log f.  NaN where |H| never reaches the level
  inside ``[f_min, f_max]``, stays above it up to ``f_max``, or A is singular or not finite.
  For the touring cars the crossing lies at a few Hz to some tens of Hz (|H| ~ b1 / omega at
  high frequency, b1 = a C_alpha,f / I_zz), so the default grid runs to 50 Hz.  The
  normalisation by the value at ax = ay = 0 is done by the callers (:mod:`lsd_ocp.qss.handling`).
  For an unstable point (Re lambda > 0) the value is the frozen-time one the thesis warns about.
* :func:`understeer_angle`: Eq 6.32-6.33, ``delta - l r / U``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

#: Bisection steps of the bandwidth refinement (log-frequency interval halved each time).
BISECTION_STEPS = 40
#: Condition number of A above which it counts as singular (no static gain, no bandwidth).
SINGULAR_COND = 1e12


def build_linearisation(vm) -> ca.Function:
    """The Function ``linearise(x, u, a_lt, friction) -> (A, B, xdot)`` at fixed ``U = x[0]``.

    Parameters
    ----------
    vm : VehicleModel
        A built vehicle model (``function`` with inputs ``x, u, a_lt, friction``).

    Returns
    -------
    casadi.Function
        Inputs as the vehicle Function: ``x`` [U m/s, V m/s, r rad/s, omega1..4 rad/s, diff
        states], ``u`` [delta rad, throttle -, brake -, diff inputs], ``a_lt`` [ax, ay m/s^2],
        ``friction`` [-].  Outputs ``A`` (n x n, n = n_x - 1, states V, r, omega1..4, diff
        states; units of d(state_i dot)/d(state_j)), ``B`` (n x n_u; the first column is the
        steer input, [state unit / s / rad]) and ``xdot`` (n) at the point.
    """
    f = vm.function
    x = ca.SX.sym("x", vm.n_x)
    u = ca.SX.sym("u", vm.n_u)
    a = ca.SX.sym("a_lt", 2)
    friction = ca.SX.sym("friction", 1)
    xdot = f(x=x, u=u, a_lt=a, friction=friction)["xdot"][1:]
    A = ca.jacobian(xdot, x[1:])
    B = ca.jacobian(xdot, u)
    fn = ca.Function("linearise", [x, u, a, friction], [A, B, xdot],
                     ["x", "u", "a_lt", "friction"], ["A", "B", "xdot"])
    if fn.has_free():
        raise RuntimeError(f"linearise has free symbols: {fn.get_free()}")
    return fn


def linearise_points(
    fn: ca.Function, x: np.ndarray, u: np.ndarray, a_lt: np.ndarray, friction: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate ``fn`` (from :func:`build_linearisation`) at N points with one mapped call.

    ``x`` (N, n_x), ``u`` (N, n_u), ``a_lt`` (N, 2).  Returns ``A`` (N, n, n), ``B`` (N, n, n_u).
    """
    x, u, a_lt = np.atleast_2d(x), np.atleast_2d(u), np.atleast_2d(a_lt)
    N = x.shape[0]
    if N == 0:
        n = fn.size1_out(0)
        return np.zeros((0, n, n)), np.zeros((0, n, fn.size2_out(1)))
    fm = fn.map(N)
    A, B, _ = fm(x.T, u.T, a_lt.T, np.full((1, N), friction))
    n = fn.size1_out(0)
    nu = fn.size2_out(1)
    A = np.asarray(A).reshape(n, N, n).transpose(1, 0, 2)
    B = np.asarray(B).reshape(n, N, nu).transpose(1, 0, 2)
    return A, B


def dominant_eig(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest real part of the eigenvalues of each A (Eq 6.24) [1/s], and all eigenvalues.

    ``A`` (N, n, n) or (n, n); rows with non-finite entries give NaN.
    """
    A = np.asarray(A, dtype=float)
    single = A.ndim == 2
    A = A[None] if single else A
    ok = np.all(np.isfinite(A), axis=(1, 2))
    lam = np.full(A.shape[:2], np.nan + 0j)
    if ok.any():
        lam[ok] = np.linalg.eigvals(A[ok])
    re = np.where(ok, np.max(np.where(ok[:, None], lam.real, -np.inf), axis=1), np.nan)
    return (re[0], lam[0]) if single else (re, lam)


def freq_response(A: np.ndarray, b: np.ndarray, c: np.ndarray, freqs: np.ndarray) -> np.ndarray:
    """``H(j 2 pi f) = c (j 2 pi f I - A)^-1 b`` for each point (Eq 6.31).

    ``A`` (N, n, n), ``b`` (N, n), ``c`` (n,), ``freqs`` [Hz] (F,).  Returns (N, F) complex.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[-1]
    s = 2j * np.pi * np.asarray(freqs, dtype=float)
    M = s[None, :, None, None] * np.eye(n) - A[:, None]
    rhs = np.broadcast_to(np.asarray(b, dtype=complex)[:, None, :, None], (*M.shape[:-1], 1))
    sol = np.linalg.solve(M, rhs)[..., 0]
    return sol @ np.asarray(c, dtype=float)


def _modal(A: np.ndarray, b: np.ndarray, c: np.ndarray):
    """Poles and residues of ``c (sI - A)^-1 b`` (for fast evaluation at many frequencies)."""
    lam, V = np.linalg.eig(A)
    w = np.linalg.solve(V, b[..., None].astype(complex))[..., 0]
    res = (c @ V) * w
    return lam, res


def _modal_safe(A: np.ndarray, b: np.ndarray, c: np.ndarray):
    """:func:`_modal` of a batch; points whose eigenvector matrix is singular (a defective A)
    get NaN poles and residues instead of failing the whole batch."""
    try:
        return _modal(A, b, c)
    except np.linalg.LinAlgError:
        pass
    lam = np.full(A.shape[:2], np.nan + 0j)
    res = np.full(A.shape[:2], np.nan + 0j)
    for i in range(A.shape[0]):
        try:
            li, ri = _modal(A[i : i + 1], b[i : i + 1], c)
            lam[i], res[i] = li[0], ri[0]
        except np.linalg.LinAlgError:
            continue
    return lam, res


#: Default level of the bandwidth crossing, |H| = 1/sqrt(2) rad/s per rad (Sec 6.3.3).
BANDWIDTH_LEVEL = 1.0 / np.sqrt(2.0)


def yaw_bandwidth(
    A: np.ndarray,
    B: np.ndarray,
    *,
    f_min: float = 0.01,
    f_max: float = 50.0,
    n_freq: int = 200,
    steer_col: int = 0,
    yaw_row: int = 1,
    level: float = BANDWIDTH_LEVEL,
) -> tuple[np.ndarray, np.ndarray]:
    """Steer -> yaw-rate bandwidth [Hz] and static gain |H(0)| [1/s] of each linear system.

    Parameters
    ----------
    A : ndarray, (N, n, n)
        State matrices.
    B : ndarray, (N, n, n_u)
        Input matrices; column ``steer_col`` is ``B_tf`` (Eq 6.28), the steer input [rad].
    f_min, f_max : float
        Frequency range searched [Hz].
    n_freq : int
        Points of the log frequency grid before the bisection refinement.
    steer_col, yaw_row : int
        Steer column of B and yaw-rate row picked by ``C_tf`` (Eq 6.29).
    level : float
        Absolute gain of the crossing [rad/s per rad]; 1/sqrt(2) is Sec 6.3.3's definition.

    Returns
    -------
    bw : ndarray, (N,)
        Lowest frequency in ``[f_min, f_max]`` at which ``|H(j 2 pi f)|`` falls through
        ``level`` from above [Hz]; NaN where |H| never reaches the level in the range, never
        falls below it up to ``f_max``, or A is singular or not finite.
    H0 : ndarray, (N,)
        Static gain ``|H(0)| = |C_tf A^-1 B_tf|`` [1/s]; NaN where A is singular or not finite.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    N, n = A.shape[0], A.shape[1]
    c = np.zeros(n)
    c[yaw_row] = 1.0
    bw = np.full(N, np.nan)
    H0 = np.full(N, np.nan)
    ok = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(B), axis=(1, 2))
    if not ok.any():
        return bw, H0
    idx = np.nonzero(ok)[0]
    Ak, bk = A[idx], B[idx, :, steer_col]
    logf = np.linspace(np.log10(f_min), np.log10(f_max), n_freq)
    with np.errstate(all="ignore"):
        lam, res = _modal_safe(Ak, bk, c)
        s_grid = 2j * np.pi * 10.0**logf  # (F,)
        grid = np.abs(np.sum(res[:, None, :] / (s_grid[None, :, None] - lam[:, None, :]), axis=-1))
        h0 = np.abs(np.sum(res / (-lam), axis=-1))
        regular = (np.isfinite(h0) & np.all(np.isfinite(lam), axis=1)
                   & (np.linalg.cond(Ak) < SINGULAR_COND))
    h0 = np.where(regular, h0, np.nan)
    # first grid interval [k-1, k] with |H| >= level at k-1 and |H| < level at k
    falls = (grid[:, :-1] >= level) & (grid[:, 1:] < level)
    has = falls.any(axis=1) & regular
    k = np.argmax(falls, axis=1)
    sel = np.nonzero(has)[0]
    if sel.size:
        lam_s, res_s = lam[sel], res[sel]
        lo_s, hi_s = logf[k[sel]], logf[k[sel] + 1]
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (lo_s + hi_s)
            s = 2j * np.pi * 10.0**mid
            m = np.abs(np.sum(res_s / (s[:, None] - lam_s), axis=-1))
            above = m >= level
            lo_s = np.where(above, mid, lo_s)
            hi_s = np.where(above, hi_s, mid)
        bw[idx[sel]] = 10.0 ** (0.5 * (lo_s + hi_s))
    H0[idx] = h0
    return bw, H0


def understeer_angle(delta, r, U, wheelbase: float):
    """Understeer angle ``delta - l r / U`` [rad] (Eq 6.32-6.33); positive = understeer."""
    return np.asarray(delta) - wheelbase * np.asarray(r) / np.asarray(U)
