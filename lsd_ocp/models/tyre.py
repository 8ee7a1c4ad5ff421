"""Tyre force models: the simplified Magic Formula of thesis App. F and the full MF of ``.tir``.

Conventions (the vehicle never sees the tyre's own axis system)
---------------------------------------------------------------
The vehicle uses the thesis' SAE axes (x forward, y right, z down; wheels 1 FL, 2 FR, 3 RL,
4 RR).  Every tyre model here is a function of

``kappa``
    longitudinal slip ratio (R*omega - U_wheel) / U_wheel (thesis Eq 5.10), -.  Positive when
    driving; positive ``kappa`` gives positive (forward) ``Fx``.
``alpha``
    slip angle, rad, defined so that positive ``alpha`` gives positive ``Fy`` (a positive
    cornering stiffness).  The vehicle computes alpha_n = delta_n - atan(V_n / U_n) in its
    y-right frame (the negative of thesis Eq 4.44) and applies ``Fy`` along its +y axis.
``Fz``
    normal load, N, positive in compression.  It may reach zero or go negative (wheel lift):
    the models floor it smoothly at 0 (:data:`EPS_FZ`), so forces vanish and stay finite.
``friction``
    road friction scale λμ (thesis Sec 7.3.1): multiplies both friction peaks on top of the
    config's own lambda_mu_x / lambda_mu_y or LMUX / LMUY.  1.0 is the nominal road; > 0.

and returns ``Fx`` (along the wheel's x axis) and ``Fy`` (along the wheel's y axis, y right),
in N.

ISO/TYDEX-W ``.tir`` files (PKY1 < 0: y left, z up, positive slip angle gives negative Fy).
The W axes are the lsd-ocp wheel axes turned by 180 degrees about x, so kappa, the slip angle
tan(alpha) = -V_y,right / U and the inclination angle gamma (a rotation about x: positive
leans the top of the wheel to the vehicle's right) are the same numbers in both systems, and
only the lateral force changes sign: ``Fy = -Fy_W(kappa, alpha, gamma)``.  This mirrors the
lateral curve about the alpha axis: the horizontal shift S_Hy keeps its sign in alpha, the
vertical shifts S_Vy and S_Vyk change sign in Fy, and camber terms keep their meaning.  A file
with PKY1 > 0 is taken as already giving positive Fy for positive alpha (no change).

Smoothing (named widths; the exact piecewise forms are available with ``smooth=False``):
:data:`EPS_SLIP` regularises the 0/0 of sigma_x/sigma at zero slip (F.2, F.3),
:data:`EPS_LOCK` floors 1 + kappa (F.1) for a locked wheel, :data:`EPS_FZ` floors the load,
:data:`EPS_SIGN` replaces sgn() in the MF curvature factors, :data:`EPS_CURV` replaces
min(E, 1), and :data:`EPS_CAMBER` replaces |gamma|.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import minimize_scalar

from lsd_ocp import smooth as sm
from lsd_ocp.config.tir import TirData
from lsd_ocp.config.tyre import MFTyreConfig, SimplifiedTyreConfig

__all__ = [
    "A_MU",
    "EPS_CAMBER",
    "EPS_CURV",
    "EPS_FZ",
    "EPS_LOCK",
    "EPS_SIGN",
    "EPS_SLIP",
    "MFParams",
    "SimplifiedParams",
    "build_tyre_function",
    "magic_formula",
    "mf_file_frame",
    "mf_forces",
    "peak_rows",
    "peak_values",
    "simplified_forces",
    "tyre_forces",
    "tyre_params",
]

#: Regularisation of the combined theoretical slip sigma = sqrt(sx^2 + sy^2 + EPS_SLIP^2), -.
#: Makes sigma_x/sigma and sigma_y/sigma (F.2, F.3) smooth at zero slip; changes the forces by
#: a relative ~(B*EPS_SLIP)^2/2 <= 1e-5 for slip stiffness factors B up to 40.
EPS_SLIP = 1e-4
#: Width of the smooth floor max(1 + kappa, 0) in F.1, -.  Keeps sigma finite for a locked
#: wheel (kappa = -1); changes 1 + kappa by < EPS_LOCK^2 / (4 (1 + kappa)), 5e-7 at kappa = -0.5.
EPS_LOCK = 1e-3
#: Width of the smooth wheel-lift floor max(Fz, 0) on the normal load, N (shared constant
#: :data:`lsd_ocp.smooth.EPS_FZ`); adds 0.008 N at 3 kN.
EPS_FZ = sm.EPS_FZ
#: Width of the smooth sgn() in the MF curvature factors (PEX4, PEY3 terms), slip units.
#: sgn multiplies a term of order (B x)^3, so the force changes by < 1e-9 relative.
EPS_SIGN = 1e-4
#: Width of the smooth min(E, 1) of the MF curvature factors, -; a shift <= 2.5e-7 for E < 0.5.
EPS_CURV = 1e-3
#: Width of the smooth |gamma| in the camber terms (PKY3), rad; exact 0 at gamma = 0.
EPS_CAMBER = 1e-4
#: MF 6.1 constant of the degressive friction scale LMU' = A_MU LMU / (1 + (A_MU - 1) LMU).
A_MU = 10.0


# ---------------------------------------------------------------------------------------------
# parameters


@dataclass(frozen=True)
class SimplifiedParams:
    """Coefficients of the simplified Magic Formula (thesis Table F.1, SI)."""

    Fz0: float
    pKx1: float
    pKx3: float
    pKy1: float
    pKy2: float
    pCx1: float
    pCy1: float
    pDx1: float
    pDy1: float
    pDx2: float
    pDy2: float
    pEx1: float
    pEy1: float
    lambda_mu_x: float = 1.0
    lambda_mu_y: float = 1.0


@dataclass(frozen=True)
class MFParams:
    """A full Magic Formula tyre: the parsed ``.tir`` data and the symmetrisation switch."""

    tir: TirData
    symmetric: bool = False

    @property
    def c(self) -> Mapping[str, float]:
        """Coefficients and scaling factors (upper-case names)."""
        return self.tir.coefficients

    @property
    def family(self) -> str:
        """``"PAC2002"`` (also MF 5.2) or ``"MF61"`` (also MF 6.2)."""
        return self.tir.family

    @property
    def fz0(self) -> float:
        """Scaled nominal load F_z0' = FNOMIN * LFZO, N (Eq 4.E1)."""
        return self.tir.fnomin * self.tir.coefficients["LFZO"]


Params = SimplifiedParams | MFParams


def tyre_params(cfg_or_params: Any) -> Params:
    """Model parameters from a tyre config, a params object or a :class:`TirData`."""
    if isinstance(cfg_or_params, SimplifiedParams | MFParams):
        return cfg_or_params
    if isinstance(cfg_or_params, SimplifiedTyreConfig):
        fields = {k: getattr(cfg_or_params, k) for k in SimplifiedParams.__dataclass_fields__}
        return SimplifiedParams(**fields)
    if isinstance(cfg_or_params, MFTyreConfig):
        return MFParams(cfg_or_params.tir_data, cfg_or_params.symmetric)
    if isinstance(cfg_or_params, TirData):
        return MFParams(cfg_or_params)
    raise TypeError(
        "expected a tyre config (SimplifiedTyreConfig, MFTyreConfig), SimplifiedParams, "
        f"MFParams or TirData, got {type(cfg_or_params).__name__}"
    )


# ---------------------------------------------------------------------------------------------
# building blocks


def magic_formula(x, B, C, D, E):
    """The Magic Formula curve ``D sin(C atan(B x - E (B x - atan(B x))))``.

    Parameters
    ----------
    x : slip (kappa, -, or tan(alpha), -); B : stiffness factor, 1/slip; C : shape factor, -;
    D : peak value (force, N, or friction, -); E : curvature factor, -.
    For E = 0 the peak D is reached at B x = tan(pi / (2 C)).
    """
    bx = B * x
    return D * ca.sin(C * ca.atan(bx - E * (bx - ca.atan(bx))))


def _load_floor(Fz, smooth: bool):
    """Smooth wheel-lift floor max(Fz, 0) (width :data:`EPS_FZ`), positive for every Fz."""
    return sm.smooth_relu(Fz, EPS_FZ) if smooth else Fz


def _sign(x, smooth: bool):
    return sm.smooth_sign(x, EPS_SIGN) if smooth else ca.sign(x)


def _min1(E, smooth: bool):
    return sm.smooth_min(E, 1.0, EPS_CURV) if smooth else ca.fmin(E, 1.0)


def _abs_camber(g, smooth: bool):
    return sm.smooth_abs(g, EPS_CAMBER) if smooth else ca.fabs(g)


def _check_gamma_zero(gamma: Any) -> None:
    if not (isinstance(gamma, int | float) and gamma == 0):
        raise ValueError("the simplified tyre model has no camber input; gamma must be 0")


# ---------------------------------------------------------------------------------------------
# simplified Magic Formula (thesis App. F)


def simplified_forces(p: SimplifiedParams, kappa, alpha, Fz, friction=1.0, *, smooth=True):
    """Simplified combined-slip Magic Formula, thesis App. F, Eq F.1-F.14.

    Parameters
    ----------
    p : SimplifiedParams
        Coefficients of Table F.1 (pKy1 > 0 in the lsd-ocp convention).
    kappa : slip ratio, - ; alpha : slip angle, rad ; Fz : normal load, N ;
    friction : road friction scale, - (multiplies lambda_mu_x and lambda_mu_y).
    smooth : bool
        True (default) regularises the 0/0 at zero slip (:data:`EPS_SLIP`), kappa = -1
        (:data:`EPS_LOCK`) and Fz <= 0 (:data:`EPS_FZ`); False gives the exact formulae
        (undefined at kappa = alpha = 0).

    Returns
    -------
    Fx, Fy : longitudinal and lateral force, N (lsd-ocp convention, module docstring).

    Notes
    -----
    sigma_x = kappa/(1+kappa), sigma_y = tan(alpha)/(1+kappa), sigma = |(sigma_x, sigma_y)|
    (F.1); F = (sigma_i/sigma) D_i Fz sin(C_i atan(B_i sigma - E_i (B_i sigma -
    atan(B_i sigma)))) (F.2, F.3); dfz = (Fz - Fz0)/Fz0 (F.4); K_x = Fz pKx1 exp(pKx3 dfz)
    (F.5), E_x = pEx1, D_x = (pDx1 + pDx2 dfz) lambda_mu_x, C_x = pCx1, B_x = K_x/(C_x D_x Fz)
    (F.6-F.9); K_y = pKy1 Fz0 sin(2 atan(Fz/(pKy2 Fz0))) (F.10), E_y, D_y, C_y, B_y likewise
    (F.11-F.14).  K_x and K_y are the slip stiffnesses dFx/dkappa and dFy/dalpha at zero slip.
    """
    fz = _load_floor(Fz, smooth)
    one_k = sm.smooth_relu(1.0 + kappa, EPS_LOCK) if smooth else 1.0 + kappa
    sx = kappa / one_k  # F.1
    sy = ca.tan(alpha) / one_k
    eps2 = EPS_SLIP**2 if smooth else 0.0
    sig = ca.sqrt(sx * sx + sy * sy + eps2)
    dfz = (fz - p.Fz0) / p.Fz0  # F.4
    # longitudinal, F.5-F.9 (B_x = K_x / (C_x D_x Fz) with K_x / Fz = pKx1 exp(pKx3 dfz))
    Dx = (p.pDx1 + p.pDx2 * dfz) * p.lambda_mu_x * friction
    Bx = p.pKx1 * ca.exp(p.pKx3 * dfz) / (p.pCx1 * Dx)
    # lateral, F.10-F.14
    Ky = p.pKy1 * p.Fz0 * ca.sin(2.0 * ca.atan(fz / (p.pKy2 * p.Fz0)))
    Dy = (p.pDy1 + p.pDy2 * dfz) * p.lambda_mu_y * friction
    By = Ky / (p.pCy1 * Dy * fz)
    Fx = sx / sig * magic_formula(sig, Bx, p.pCx1, Dx * fz, p.pEx1)  # F.2
    Fy = sy / sig * magic_formula(sig, By, p.pCy1, Dy * fz, p.pEy1)  # F.3
    return Fx, Fy


# ---------------------------------------------------------------------------------------------
# full Magic Formula (PAC2002 / MF 5.2 and MF 6.1), in the .tir file's own frame


def mf_file_frame(
    p: MFParams, kappa, alpha, Fz, friction=1.0, gamma=0.0, *, smooth=True
) -> dict[str, Any]:
    """Full Magic Formula Fx, Fy in the ``.tir`` file's own lateral convention.

    Equation numbers refer to Pacejka, Tire and Vehicle Dynamics (3rd ed., 2012), Sec 4.3.2
    (4.E1-4.E67), which match the MF-Tyre 6.1 manual; the PAC2002 / MF 5.2 family differs
    where noted (``fam == "PAC2002"``).  No turn slip (all zeta = 1), no speed dependence of
    friction (LMUV unused), forward rolling (sgn V_cx = +1).

    Parameters
    ----------
    p : MFParams
    kappa : slip ratio, - ; alpha : slip angle, rad (alpha* = tan(alpha), 4.E3) ;
    Fz : load, N ; friction : road friction scale (multiplies LMUX and LMUY), - ;
    gamma : inclination angle, rad (gamma* = sin(gamma) for MF 6.1, 4.E4; gamma for PAC2002) ;
    smooth : see module docstring.

    Returns
    -------
    dict with ``Fx``, ``Fy`` (combined, N), ``Fx0``, ``Fy0`` (pure slip, N), ``Kx`` (N),
    ``Ky`` (N/rad), ``SHx``, ``SVx`` (N), ``SHy``, ``SVy`` (N), ``mux``, ``muy``, ``Gxa``,
    ``Gyk``, ``SVyk`` (N), all in the file's frame (Fy positive along the file's y axis).
    """
    c = p.c
    fam = p.family
    mf61 = fam == "MF61"
    fz = _load_floor(Fz, smooth)
    fz0 = p.fz0  # 4.E1
    dfz = (fz - fz0) / fz0  # 4.E2a
    dpi = p.tir.dpi  # 4.E2b (0 unless INFLPRES and NOMPRES are given, MF 6.1 only)
    a_s = ca.tan(alpha)  # 4.E3
    lmux = c["LMUX"] * friction  # LMUX* (4.E7 with LMUV unused) times the road scale
    lmuy = c["LMUY"] * friction
    if mf61:
        g_s = ca.sin(gamma)  # 4.E4
        g_x = gamma
        g_y = g_s
        lmux_p = A_MU * lmux / (1.0 + (A_MU - 1.0) * lmux)  # 4.E8
        lmuy_p = A_MU * lmuy / (1.0 + (A_MU - 1.0) * lmuy)
    else:  # PAC2002: gamma_x = gamma LGAX, gamma_y = gamma LGAY; LMU used directly
        g_s = gamma
        g_x = gamma * c["LGAX"]
        g_y = gamma * c["LGAY"]
        lmux_p = lmux
        lmuy_p = lmuy

    # ---- pure longitudinal slip, 4.E9-4.E18
    SHx = (c["PHX1"] + c["PHX2"] * dfz) * c["LHX"]  # 4.E17
    kx = kappa + SHx  # 4.E10
    Cx = c["PCX1"] * c["LCX"]  # 4.E11
    press_x = 1.0 + c["PPX3"] * dpi + c["PPX4"] * dpi**2
    mux = (c["PDX1"] + c["PDX2"] * dfz) * press_x * (1.0 - c["PDX3"] * g_x**2) * lmux  # 4.E13
    Dx = mux * fz  # 4.E12
    Ex = (
        (c["PEX1"] + c["PEX2"] * dfz + c["PEX3"] * dfz**2)
        * (1.0 - c["PEX4"] * _sign(kx, smooth))
        * c["LEX"]
    )  # 4.E14
    Ex = _min1(Ex, smooth)
    Kx = (
        fz
        * (c["PKX1"] + c["PKX2"] * dfz)
        * ca.exp(c["PKX3"] * dfz)
        * (1.0 + c["PPX1"] * dpi + c["PPX2"] * dpi**2)
        * c["LKX"]
    )  # 4.E15
    Bx = Kx / (Cx * Dx)  # 4.E16 (Dx > 0: the load floor keeps fz > 0)
    SVx = fz * (c["PVX1"] + c["PVX2"] * dfz) * c["LVX"] * lmux_p  # 4.E18
    Fx0 = magic_formula(kx, Bx, Cx, Dx, Ex) + SVx  # 4.E9

    # ---- pure lateral slip, 4.E19-4.E30
    Cy = c["PCY1"] * c["LCY"]  # 4.E21
    abs_g = _abs_camber(g_y, smooth)
    if mf61:
        press_y = 1.0 + c["PPY3"] * dpi + c["PPY4"] * dpi**2
        muy = (c["PDY1"] + c["PDY2"] * dfz) * press_y * (1.0 - c["PDY3"] * g_s**2) * lmuy
        Ky = (
            c["PKY1"]
            * fz0
            * (1.0 + c["PPY1"] * dpi)
            * (1.0 - c["PKY3"] * abs_g)
            * ca.sin(
                c["PKY4"]
                * ca.atan(fz / fz0 / ((c["PKY2"] + c["PKY5"] * g_s**2) * (1.0 + c["PPY2"] * dpi)))
            )
            * c["LKY"]
        )  # 4.E25
        SVyg = fz * (c["PVY3"] + c["PVY4"] * dfz) * g_s * c["LKYC"] * lmuy_p  # 4.E28
        SVy = fz * (c["PVY1"] + c["PVY2"] * dfz) * c["LVY"] * lmuy_p + SVyg  # 4.E29
        Kyg0 = fz * (c["PKY6"] + c["PKY7"] * dfz) * (1.0 + c["PPY5"] * dpi) * c["LKYC"]  # 4.E30
        SHy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"] + (Kyg0 * g_s - SVyg) / Ky  # 4.E27
        e_cam = 1.0 + c["PEY5"] * g_s**2
    else:
        muy = (c["PDY1"] + c["PDY2"] * dfz) * (1.0 - c["PDY3"] * g_y**2) * lmuy
        Ky = (
            c["PKY1"]
            * fz0
            * ca.sin(2.0 * ca.atan(fz / (c["PKY2"] * fz0)))
            * (1.0 - c["PKY3"] * abs_g)
            * c["LKY"]
        )
        SVy = (
            fz
            * ((c["PVY1"] + c["PVY2"] * dfz) * c["LVY"] + (c["PVY3"] + c["PVY4"] * dfz) * g_y)
            * lmuy
        )
        SHy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"] + c["PHY3"] * g_y
        e_cam = 1.0
    ay = a_s + SHy  # 4.E20
    Dy = muy * fz  # 4.E22
    Ey = (
        (c["PEY1"] + c["PEY2"] * dfz)
        * (e_cam - (c["PEY3"] + c["PEY4"] * g_s) * _sign(ay, smooth))
        * c["LEY"]
    )  # 4.E24
    Ey = _min1(Ey, smooth)
    By = Ky / (Cy * Dy)  # 4.E26
    Fy0 = magic_formula(ay, By, Cy, Dy, Ey) + SVy  # 4.E19

    # ---- combined slip, 4.E50-4.E67 (cosine weighting functions)
    rbx = c["RBX1"] + (c["RBX3"] * g_s**2 if mf61 else 0.0)
    Bxa = rbx * ca.cos(ca.atan(c["RBX2"] * kappa)) * c["LXAL"]  # 4.E54
    Cxa = c["RCX1"]  # 4.E55
    Exa = _min1(c["REX1"] + c["REX2"] * dfz, smooth)  # 4.E56
    SHxa = c["RHX1"]  # 4.E57
    a_S = a_s + SHxa  # 4.E53
    Gxa = _cos_weight(a_S, Bxa, Cxa, Exa) / _cos_weight(SHxa, Bxa, Cxa, Exa)  # 4.E51, 4.E52
    Fx = Gxa * Fx0  # 4.E50

    rby = c["RBY1"] + (c["RBY4"] * g_s**2 if mf61 else 0.0)
    Byk = rby * ca.cos(ca.atan(c["RBY2"] * (a_s - c["RBY3"]))) * c["LYKA"]  # 4.E62
    Cyk = c["RCY1"]  # 4.E63
    Eyk = _min1(c["REY1"] + c["REY2"] * dfz, smooth)  # 4.E64
    SHyk = c["RHY1"] + c["RHY2"] * dfz  # 4.E65
    k_S = kappa + SHyk  # 4.E61
    Gyk = _cos_weight(k_S, Byk, Cyk, Eyk) / _cos_weight(SHyk, Byk, Cyk, Eyk)  # 4.E59, 4.E60
    DVyk = (
        muy
        * fz
        * (c["RVY1"] + c["RVY2"] * dfz + c["RVY3"] * g_s)
        * ca.cos(ca.atan(c["RVY4"] * a_s))
    )  # 4.E67
    SVyk = DVyk * ca.sin(c["RVY5"] * ca.atan(c["RVY6"] * kappa)) * c["LVYKA"]  # 4.E66
    Fy = Gyk * Fy0 + SVyk  # 4.E58
    return {
        "Fx": Fx, "Fy": Fy, "Fx0": Fx0, "Fy0": Fy0, "Kx": Kx, "Ky": Ky,
        "SHx": SHx, "SVx": SVx, "SHy": SHy, "SVy": SVy, "mux": mux, "muy": muy,
        "Gxa": Gxa, "Gyk": Gyk, "SVyk": SVyk,
    }  # fmt: skip


def _cos_weight(x, B, C, E):
    """``cos(C atan(B x - E (B x - atan(B x))))``, the MF combined-slip weighting shape."""
    bx = B * x
    return ca.cos(C * ca.atan(bx - E * (bx - ca.atan(bx))))


def mf_forces(p: MFParams, kappa, alpha, Fz, friction=1.0, gamma=0.0, *, smooth=True):
    """Full Magic Formula combined-slip Fx, Fy (N) in the lsd-ocp convention.

    ``Fy = s * Fy_file`` with s = :attr:`TirData.lateral_sign` (-1 for ISO/TYDEX-W files,
    PKY1 < 0), see the module docstring.  With ``p.symmetric`` the tyre is averaged with its
    mirror image: Fx(k, a) = (Fx_f(k, a) + Fx_f(k, -a)) / 2, Fy(k, a) = (Fy_f(k, a) -
    Fy_f(k, -a)) / 2 (camber mirrored too), which removes every lateral offset.
    Arguments as :func:`mf_file_frame`.
    """
    s = p.tir.lateral_sign
    r = mf_file_frame(p, kappa, alpha, Fz, friction, gamma, smooth=smooth)
    if not p.symmetric:
        return r["Fx"], s * r["Fy"]
    m = mf_file_frame(p, kappa, -alpha, Fz, friction, -gamma, smooth=smooth)
    return 0.5 * (r["Fx"] + m["Fx"]), 0.5 * s * (r["Fy"] - m["Fy"])


# ---------------------------------------------------------------------------------------------
# public entry points


def tyre_forces(cfg_or_params: Any, kappa, alpha, Fz, friction=1.0, *, gamma=0.0, smooth=True):
    """Tyre forces (Fx, Fy), N, of any tyre config; a pure function of floats, SX or MX.

    Parameters
    ----------
    cfg_or_params : SimplifiedTyreConfig, MFTyreConfig, SimplifiedParams, MFParams or TirData
    kappa : slip ratio (R omega - U)/U, - ; alpha : slip angle, rad (positive gives Fy > 0) ;
    Fz : normal load, N (compression positive) ; friction : road friction scale, - ;
    gamma : inclination angle, rad (full MF only; the simplified model requires 0) ;
    smooth : use the smooth approximations (default) or the exact piecewise formulae.

    Returns
    -------
    Fx, Fy : N, along the wheel's x (forward) and y (right) axes.
    """
    p = tyre_params(cfg_or_params)
    if isinstance(p, SimplifiedParams):
        _check_gamma_zero(gamma)
        return simplified_forces(p, kappa, alpha, Fz, friction, smooth=smooth)
    return mf_forces(p, kappa, alpha, Fz, friction, gamma, smooth=smooth)


def build_tyre_function(cfg: Any) -> ca.Function:
    """The tyre model as one scalar SX ``casadi.Function`` named ``"tyre"``.

    Inputs ``kappa`` (-), ``alpha`` (rad), ``Fz`` (N), ``friction`` (-); outputs ``Fx``,
    ``Fy`` (N), in the lsd-ocp convention (module docstring), camber 0.  Map it over the
    corners with ``tyre.map(4)``.
    """
    k, a, fz, fr = (ca.SX.sym(n) for n in ("kappa", "alpha", "Fz", "friction"))
    Fx, Fy = tyre_forces(cfg, k, a, fz, fr)
    f = ca.Function(
        "tyre", [k, a, fz, fr], [Fx, Fy], ["kappa", "alpha", "Fz", "friction"], ["Fx", "Fy"]
    )
    if f.has_free():
        raise RuntimeError(f"tyre Function has free symbols: {f.get_free()}")
    return f


def _argmax(fun, lo: float, hi: float, n: int = 401) -> tuple[float, float]:
    """Location and value of the maximum of ``fun`` (vectorised) on [lo, hi]."""
    x = np.linspace(lo, hi, n)
    y = fun(x)
    y[~np.isfinite(y)] = -np.inf  # the exact (smooth=False) simplified model is 0/0 at 0
    i = int(np.argmax(y))
    a, b = x[max(i - 1, 0)], x[min(i + 1, n - 1)]
    if i in (0, n - 1):
        return float(x[i]), float(y[i])
    res = minimize_scalar(
        lambda t: -float(fun(np.array([t]))[0]),
        bounds=(a, b),
        method="bounded",
        options={"xatol": 1e-10},
    )
    return float(res.x), float(-res.fun)


def peak_values(
    cfg: Any, Fz: float, friction: float = 1.0, *, smooth: bool = True
) -> dict[str, float]:
    """Pure-slip peak friction and where it occurs, found numerically (camber 0).

    Parameters
    ----------
    cfg : a tyre config or params (see :func:`tyre_params`); Fz : normal load, N ;
    friction : road friction scale, - ; smooth : as in :func:`tyre_forces` (the slopes
    ``Kx``, ``Ky`` at zero slip need ``smooth=True`` for the simplified model).

    Returns
    -------
    dict
        ``mu_x`` (-) and ``kappa_peak`` (-): max Fx(kappa, 0)/Fz over kappa in [0, 1];
        ``mu_x_brake``, ``kappa_peak_brake``: max -Fx/Fz over kappa in [-0.9, 0];
        ``mu_y``, ``alpha_peak`` (rad), ``alpha_peak_deg``: max Fy(0, alpha)/Fz over alpha in
        [0, 0.6] rad; ``mu_y_neg``, ``alpha_peak_neg``: max -Fy/Fz over alpha in [-0.6, 0];
        ``Kx`` (N) and ``Ky`` (N/rad): dFx/dkappa and dFy/dalpha at kappa = alpha = 0;
        ``Fz`` (N).  A peak at an end of its range means the curve has no interior maximum.
    """
    k, a = ca.SX.sym("kappa"), ca.SX.sym("alpha")
    Fx, Fy = tyre_forces(cfg, k, a, float(Fz), float(friction), smooth=smooth)
    jac = ca.Function("tyre_jac", [k, a], [ca.jacobian(Fx, k), ca.jacobian(Fy, a)])
    fx = ca.Function("fx", [k], [ca.substitute(Fx, a, 0.0)])
    fy = ca.Function("fy", [a], [ca.substitute(Fy, k, 0.0)])

    def vec(f, sign):  # a 1 x n row input evaluates the scalar Function column by column
        return lambda x: sign * np.asarray(f(ca.DM(x).T)).ravel() / Fz

    kp, mux = _argmax(vec(fx, 1.0), 0.0, 1.0)
    kb, muxb = _argmax(vec(fx, -1.0), -0.9, 0.0)
    ap, muy = _argmax(vec(fy, 1.0), 0.0, 0.6)
    an, muyn = _argmax(vec(fy, -1.0), -0.6, 0.0)
    kx, ky = (float(v) for v in jac(0.0, 0.0))
    return {
        "Fz": float(Fz),
        "mu_x": mux, "kappa_peak": kp,
        "mu_x_brake": muxb, "kappa_peak_brake": kb,
        "mu_y": muy, "alpha_peak": ap, "alpha_peak_deg": math.degrees(ap),
        "mu_y_neg": muyn, "alpha_peak_neg": an,
        "Kx": kx, "Ky": ky,
    }  # fmt: skip


def peak_rows(cfg: Any) -> list[tuple[str, float, str]]:
    """(name, value, unit) rows of the pure-slip peaks at 0.5, 1 and 2 times the nominal load,
    which ``lsd-ocp check`` lists after a tyre section's own rows (:func:`peak_values`: peak
    mu_x and its kappa, peak mu_y and its slip angle in degrees).

    Parameters
    ----------
    cfg : a tyre config or params (see :func:`tyre_params`); the nominal load is ``Fz0`` of
        the simplified model or ``FNOMIN * LFZO`` of a ``.tir`` file.
    """
    p = tyre_params(cfg)
    fz0 = p.Fz0 if isinstance(p, SimplifiedParams) else p.fz0
    rows: list[tuple[str, float, str]] = []
    for factor in (0.5, 1.0, 2.0):
        pv = peak_values(cfg, factor * fz0)
        fz = f"{factor * fz0:.0f} N"
        rows += [
            (f"tyre.peak mu_x @ {fz}", round(pv["mu_x"], 4), "-"),
            (f"tyre.peak kappa @ {fz}", round(pv["kappa_peak"], 4), "-"),
            (f"tyre.peak mu_y @ {fz}", round(pv["mu_y"], 4), "-"),
            (f"tyre.peak alpha @ {fz}", round(pv["alpha_peak_deg"], 3), "deg"),
        ]
    return rows
