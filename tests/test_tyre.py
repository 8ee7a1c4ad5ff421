"""Tyre models: simplified MF (thesis App. F, Eq F.1-F.14), full MF (.tir), reader, config.

Reference values come from closed forms of the Magic Formula (the peak D is reached at
B x = tan(pi / (2 C)) when E = 0; the slope at the origin is B C D = K), from the coefficients
of the real PAC2002 files in tests/data/tyres (Project Chrono, BSD-3), or from the thesis
(App. F behaviours, Sec 5.2 grip level).  Nothing here is a number produced by the code itself.
"""

from __future__ import annotations

import itertools
import math

import casadi as ca
import numpy as np
import pytest
import yaml
from conftest import CONFIGS, TEST_DATA
from pydantic import TypeAdapter, ValidationError
from scipy.optimize import brentq

from lsd_ocp.config.tir import (
    SCALING_NAMES,
    TirError,
    parse_tir,
    read_tir,
    tir_from_coefficients,
    write_tir,
)
from lsd_ocp.config.tyre import MFTyreConfig, SimplifiedTyreConfig, TyreConfig
from lsd_ocp.models import tyre as T

TIR_FILES = sorted((TEST_DATA / "tyres").glob("*.tir"))
SAMPLE = CONFIGS / "tyres" / "sample.tir"
ADAPTER = TypeAdapter(TyreConfig)

# A simplified set with round numbers (not the shipped one), used for closed-form checks.
SIMPLE = dict(
    model="simplified", Fz0=4000.0, pKx1=30.0, pKx3=-0.3, pKy1=25.0, pKy2=2.5, pCx1=1.6,
    pCy1=1.4, pDx1=1.5, pDy1=1.4, pDx2=-0.2, pDy2=-0.25, pEx1=0.3, pEy1=-0.5,
)  # fmt: skip
LOADS = (800.0, 2000.0, 4000.0, 6500.0)


def simple_cfg(**kw) -> SimplifiedTyreConfig:
    return SimplifiedTyreConfig.model_validate({**SIMPLE, **kw})


def slick() -> SimplifiedTyreConfig:
    return ADAPTER.validate_python(
        yaml.safe_load((CONFIGS / "tyres" / "racing_slick.yaml").read_text())
    )


def mf_equivalent(s: dict, lateral_sign: float = -1.0, family: str = "PAC2002"):
    """MF coefficients equivalent in pure slip to the simplified set ``s``.

    F.5 is MF's Kx = Fz (PKX1 + PKX2 dfz) exp(PKX3 dfz) with PKX2 = 0; F.10 is MF's
    Ky = PKY1 Fz0 sin(2 atan(Fz / (PKY2 Fz0))) (PKY4 = 2 in MF 6.1); ISO files have PKY1 < 0.
    """
    coeffs = dict(
        PCX1=s["pCx1"], PDX1=s["pDx1"], PDX2=s["pDx2"], PEX1=s["pEx1"], PKX1=s["pKx1"],
        PKX3=s["pKx3"], PCY1=s["pCy1"], PDY1=s["pDy1"], PDY2=s["pDy2"], PEY1=s["pEy1"],
        PKY1=lateral_sign * s["pKy1"], PKY2=s["pKy2"],
    )  # fmt: skip
    return tir_from_coefficients(coeffs, fnomin=s["Fz0"], family=family)


def fx_fy(cfg, kappa, alpha, fz, friction=1.0, **kw):
    fx, fy = T.tyre_forces(cfg, kappa, alpha, fz, friction, **kw)
    return float(fx), float(fy)


def derivative(
    cfg, wrt: str, kappa: float, alpha: float, fz: float, out: int, smooth: bool = True
) -> float:
    """d(Fx or Fy)/d(kappa or alpha) by CasADi AD on SX symbols."""
    k, a = ca.SX.sym("k"), ca.SX.sym("a")
    F = T.tyre_forces(cfg, k, a, fz, smooth=smooth)[out]
    J = ca.Function("j", [k, a], [ca.jacobian(F, k if wrt == "kappa" else a)])
    return float(J(kappa, alpha))


# ---------------------------------------------------------------------------------------------
# symmetry and zero slip


def test_simplified_symmetry_and_zero_force():
    # F.1-F.3: in pure slip Fx is odd in sigma_x = kappa/(1+kappa) (not in kappa); Fy is odd
    # and Fx even in alpha.  (EPS_LOCK changes 1 + kappa by < 1e-6, hence rel=1e-6.)
    cfg = simple_cfg()
    for fz in LOADS:
        assert fx_fy(cfg, 0.0, 0.0, fz) == (0.0, 0.0)
        for k1 in (0.02, 0.1, 0.4):
            k2 = -k1 / (1.0 + 2.0 * k1)  # sigma_x(k2) = -sigma_x(k1)
            for smooth, rel in ((False, 1e-12), (True, 1e-6)):
                fx1 = fx_fy(cfg, k1, 0.0, fz, smooth=smooth)[0]
                assert fx_fy(cfg, k2, 0.0, fz, smooth=smooth)[0] == pytest.approx(-fx1, rel=rel)
            assert fx_fy(cfg, -k1, 0.0, fz)[0] != pytest.approx(-fx1, rel=1e-3)
            for a in (0.0, 0.03, 0.2):
                fx1, fy1 = fx_fy(cfg, k1, a, fz)
                fxm, fym = fx_fy(cfg, k1, -a, fz)
                assert fxm == pytest.approx(fx1, rel=1e-12)
                assert fym == pytest.approx(-fy1, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("family", ["PAC2002", "MF61"])
def test_mf_without_offsets_is_odd(family):
    # Pure MF (4.E9, 4.E19) with zero shifts is odd; Gxa even in alpha, Gyk even in kappa.
    tir = tir_from_coefficients(
        dict(PCX1=1.6, PDX1=1.2, PDX2=-0.1, PEX1=0.3, PKX1=20.0, PKX3=0.1, RBX1=12.0,
             RBX2=8.0, RCX1=1.1, PCY1=1.3, PDY1=1.0, PDY2=-0.15, PEY1=-0.4, PKY1=-15.0,
             PKY2=1.7, RBY1=7.0, RBY2=3.0, RCY1=1.05),
        fnomin=4000.0, family=family,
    )  # fmt: skip
    for fz in LOADS:
        assert fx_fy(tir, 0.0, 0.0, fz) == (0.0, 0.0)
        for k in (0.0, 0.03, 0.2):
            for a in (0.0, 0.04, 0.25):
                fx, fy = fx_fy(tir, k, a, fz)
                assert fx_fy(tir, -k, a, fz)[0] == pytest.approx(-fx, rel=1e-12, abs=1e-9)
                assert fx_fy(tir, k, -a, fz)[1] == pytest.approx(-fy, rel=1e-12, abs=1e-9)
                assert fx_fy(tir, -k, a, fz)[1] == pytest.approx(fy, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("path", TIR_FILES, ids=lambda p: p.name)
def test_real_tir_offsets(path):
    # PAC2002 4.E9/4.E18: at kappa_x = kappa + S_Hx = 0 the force is the vertical shift
    # S_Vx = Fz (PVX1 + PVX2 dfz) LVX LMUX; likewise Fy = -S_Vy at alpha_y = tan(alpha) + S_Hy
    # = 0 (minus: the ISO lateral axis points left, lsd-ocp's right).  The files' shifts are
    # small but nonzero, so Fx(0,0) and Fy(0,0) are not zero.
    d = read_tir(path)
    c = d.coefficients
    fz = d.fnomin
    fz0 = d.fnomin * c["LFZO"]
    dfz = (fz - fz0) / fz0
    shx = (c["PHX1"] + c["PHX2"] * dfz) * c["LHX"]
    svx = fz * (c["PVX1"] + c["PVX2"] * dfz) * c["LVX"] * c["LMUX"]
    shy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"]
    svy = fz * (c["PVY1"] + c["PVY2"] * dfz) * c["LVY"] * c["LMUY"]
    assert shy != 0.0 and svy != 0.0
    exact = {"smooth": False}  # closed forms of the equations (smoothing: own test)
    assert fx_fy(d, -shx, 0.0, fz, **exact)[0] == pytest.approx(svx, rel=1e-9)
    assert fx_fy(d, 0.0, math.atan(-shy), fz, **exact)[1] == pytest.approx(-svy, rel=1e-9)
    assert abs(fx_fy(d, 0.0, 0.0, fz)[1]) > 1.0  # so Fy(0, 0) is not zero (N)


@pytest.mark.parametrize("path", TIR_FILES, ids=lambda p: p.name)
def test_symmetric_option_removes_offsets(path):
    # symmetric: the tyre averaged with its mirror image is exactly odd in alpha.
    cfg = MFTyreConfig(model="mf", tir=path, symmetric=True)
    fz = read_tir(path).fnomin
    assert fx_fy(cfg, 0.05, 0.0, fz)[1] == pytest.approx(0.0, abs=1e-9)
    for k in (0.0, 0.05, -0.1):
        for a in (0.02, 0.15):
            fx, fy = fx_fy(cfg, k, a, fz)
            fx2, fy2 = fx_fy(cfg, k, -a, fz)
            assert fx2 == pytest.approx(fx, rel=1e-12)
            assert fy2 == pytest.approx(-fy, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# peaks from the coefficients


def x_peak(C: float, E: float) -> float:
    """Solve B x - E (B x - atan(B x)) = tan(pi / (2 C)) for B x (the MF peak)."""
    t = math.tan(math.pi / (2.0 * C))
    return brentq(lambda x: x - E * (x - math.atan(x)) - t, 0.0, 1e3)


def test_simplified_peak_closed_form():
    # F.2/F.3 in pure slip: max = D Fz where B sigma solves the MF peak condition; then
    # kappa* = sigma*/(1 - sigma*) (F.1 with alpha = 0) and tan(alpha*) = sigma* (kappa = 0).
    s = SIMPLE
    cfg = simple_cfg()
    for fz in LOADS:
        dfz = (fz - s["Fz0"]) / s["Fz0"]  # F.4
        Dx = s["pDx1"] + s["pDx2"] * dfz  # F.7
        Bx = s["pKx1"] * math.exp(s["pKx3"] * dfz) / (s["pCx1"] * Dx)  # F.5, F.9
        Ky = s["pKy1"] * s["Fz0"] * math.sin(2 * math.atan(fz / (s["pKy2"] * s["Fz0"])))
        Dy = s["pDy1"] + s["pDy2"] * dfz  # F.12
        By = Ky / (s["pCy1"] * Dy * fz)  # F.14
        sx = x_peak(s["pCx1"], s["pEx1"]) / Bx
        sy = x_peak(s["pCy1"], s["pEy1"]) / By
        pv = T.peak_values(cfg, fz, smooth=False)
        assert pv["mu_x"] == pytest.approx(Dx, rel=1e-6)
        assert pv["mu_y"] == pytest.approx(Dy, rel=1e-6)
        assert pv["kappa_peak"] == pytest.approx(sx / (1.0 - sx), rel=1e-3)
        assert pv["alpha_peak"] == pytest.approx(math.atan(sy), rel=1e-3)
        # braking: sigma_x = -sx at kappa = -sx / (1 + sx)
        assert pv["mu_x_brake"] == pytest.approx(Dx, rel=1e-6)
        assert pv["kappa_peak_brake"] == pytest.approx(-sx / (1.0 + sx), rel=1e-3)


@pytest.mark.parametrize("family", ["PAC2002", "MF61"])
def test_mf_peak_closed_form_e0(family):
    # E = 0: peak D = mu Fz at B x = tan(pi/(2C)), B = K/(C D) (4.E9-4.E26).
    c = dict(
        PCX1=1.7,
        PDX1=1.3,
        PDX2=-0.12,
        PKX1=25.0,
        PKX2=2.0,
        PKX3=0.2,
        LMUX=0.9,
        PCY1=1.35,
        PDY1=1.1,
        PDY2=-0.2,
        PKY1=-18.0,
        PKY2=1.6,
        LKY=1.1,
        LFZO=0.9,
    )
    tir = tir_from_coefficients(c, fnomin=4000.0, family=family)
    fz0 = 4000.0 * c["LFZO"]
    for fz in LOADS:
        dfz = (fz - fz0) / fz0
        mux = (c["PDX1"] + c["PDX2"] * dfz) * c["LMUX"]
        kx = fz * (c["PKX1"] + c["PKX2"] * dfz) * math.exp(c["PKX3"] * dfz)
        muy = c["PDY1"] + c["PDY2"] * dfz
        ky = abs(c["PKY1"]) * fz0 * math.sin(2 * math.atan(fz / (c["PKY2"] * fz0))) * c["LKY"]
        bx = kx / (c["PCX1"] * mux * fz)
        by = ky / (c["PCY1"] * muy * fz)
        pv = T.peak_values(tir, fz, smooth=False)
        assert pv["mu_x"] == pytest.approx(mux, rel=1e-6)
        assert pv["mu_y"] == pytest.approx(muy, rel=1e-6)
        assert pv["kappa_peak"] == pytest.approx(math.tan(math.pi / (2 * c["PCX1"])) / bx, rel=1e-3)
        assert pv["alpha_peak"] == pytest.approx(
            math.atan(math.tan(math.pi / (2 * c["PCY1"])) / by), rel=1e-3
        )  # alpha* = tan(a)
        assert pv["Kx"] == pytest.approx(kx, rel=1e-5)
        assert pv["Ky"] == pytest.approx(ky, rel=1e-5)


# ---------------------------------------------------------------------------------------------
# combined slip


@pytest.mark.parametrize("which", ["slick", "sample.tir"])
def test_combined_slip_reduces_both_forces(which):
    # Friction circle (F.1-F.3) and the cosine weights Gxa, Gyk (4.E51, 4.E59) both reduce the
    # force in one direction when slip is added in the other.
    cfg = slick() if which == "slick" else MFTyreConfig(model="mf", tir=SAMPLE)
    for fz in (1500.0, 3000.0, 5000.0):
        for k in (0.03, 0.1, 0.3):
            for a in (0.03, 0.1, 0.3):
                fx_c, fy_c = fx_fy(cfg, k, a, fz)
                fx_p = fx_fy(cfg, k, 0.0, fz)[0]
                fy_p = fx_fy(cfg, 0.0, a, fz)[1]
                assert 0.0 < fx_c < fx_p
                assert 0.0 < fy_c < fy_p


# ---------------------------------------------------------------------------------------------
# simplified vs full MF


@pytest.mark.parametrize("family", ["PAC2002", "MF61"])
@pytest.mark.parametrize("lateral_sign", [-1.0, 1.0], ids=["ISO", "positive"])
def test_simplified_agrees_with_full_mf_in_pure_slip(family, lateral_sign):
    # With the coefficient mapping of mf_equivalent, F.2 at alpha = 0 is the MF pure curve
    # evaluated at sigma_x = kappa/(1+kappa), and F.3 at kappa = 0 is the MF curve at
    # alpha* = tan(alpha); ISO files (PKY1 < 0) are mirrored to the same lsd-ocp force.
    cfg = simple_cfg()
    tir = mf_equivalent(SIMPLE, lateral_sign, family)
    for smooth, rel in ((False, 1e-12), (True, 1e-4)):
        for fz in LOADS:
            for k in (-0.5, -0.1, -0.02, 0.01, 0.05, 0.12, 0.6):
                fx_s = fx_fy(cfg, k, 0.0, fz, smooth=smooth)[0]
                fx_m = fx_fy(tir, k / (1.0 + k), 0.0, fz, smooth=smooth)[0]
                assert fx_s == pytest.approx(fx_m, rel=rel)
            for a in (-0.3, -0.05, 0.01, 0.08, 0.4):
                fy_s = fx_fy(cfg, 0.0, a, fz, smooth=smooth)[1]
                fy_m = fx_fy(tir, 0.0, a, fz, smooth=smooth)[1]
                assert fy_s == pytest.approx(fy_m, rel=rel)


def test_iso_mirror_rule():
    # docs/tyre.md: an ISO file (PKY1 < 0) gives Fy = -Fy_W(kappa, alpha, gamma): the same
    # lsd-ocp force as a file with PKY1 > 0 whose vertical shifts (PVY1, PVY3, RVY1) are
    # negated and whose horizontal shifts (PHY1, PHY3), curvature asymmetry (PEY3) and
    # camber stiffness terms (PKY3) are kept.
    base = dict(PCX1=1.6, PDX1=1.2, PKX1=20.0, RBX1=10.0, RCX1=1.0, PCY1=1.3, PDY1=1.0,
                PKY2=1.5, PKY3=0.5, PHY1=0.004, PHY3=0.05, PEY1=-0.2, PEY3=0.4, RBY1=6.0,
                RCY1=1.0, RVY5=1.9, RVY6=2.0)  # fmt: skip
    iso = tir_from_coefficients(
        {**base, "PKY1": -15.0, "PVY1": 0.03, "PVY3": -0.3, "RVY1": 0.01}, fnomin=4000.0
    )
    pos = tir_from_coefficients(
        {**base, "PKY1": 15.0, "PVY1": -0.03, "PVY3": 0.3, "RVY1": -0.01}, fnomin=4000.0
    )
    assert iso.lateral_sign == -1.0 and pos.lateral_sign == 1.0
    for g in (0.0, 0.02):
        for k in (0.0, 0.08):
            for a in (-0.1, 0.0, 0.05):
                fi = fx_fy(iso, k, a, 3500.0, gamma=g)
                fp = fx_fy(pos, k, a, 3500.0, gamma=g)
                assert fi == pytest.approx(fp, rel=1e-12, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# real .tir files


@pytest.mark.parametrize("path", TIR_FILES, ids=lambda p: p.name)
def test_real_tir_sign_and_stiffness(path):
    d = read_tir(path)
    c = d.coefficients
    assert c["PKY1"] < 0.0  # ISO/TYDEX-W files (SOURCE.md)
    fz = d.fnomin
    # lsd-ocp convention: positive alpha -> positive Fy, positive kappa -> positive Fx
    assert fx_fy(d, 0.0, 0.05, fz)[1] > 0.0 > fx_fy(d, 0.0, -0.05, fz)[1]
    assert fx_fy(d, 0.05, 0.0, fz)[0] > 0.0 > fx_fy(d, -0.05, 0.0, fz)[0]
    fz0 = d.fnomin * c["LFZO"]
    dfz = (fz - fz0) / fz0
    # 4.E15: Kx = Fz (PKX1 + PKX2 dfz) exp(PKX3 dfz) LKX, the slope at kappa_x = 0
    kx = fz * (c["PKX1"] + c["PKX2"] * dfz) * math.exp(c["PKX3"] * dfz) * c["LKX"]
    shx = (c["PHX1"] + c["PHX2"] * dfz) * c["LHX"]
    assert derivative(d, "kappa", -shx, 0.0, fz, 0) == pytest.approx(kx, rel=1e-5)
    # PAC2002 Kya (camber 0): |PKY1| Fz0' sin(2 atan(Fz / (PKY2 Fz0'))) LKY, the slope in
    # alpha* = tan(alpha) at alpha_y = 0, i.e. dFy/dalpha = Ky (1 + S_Hy^2) there.
    ky = abs(c["PKY1"]) * fz0 * math.sin(2 * math.atan(fz / (c["PKY2"] * fz0))) * c["LKY"]
    shy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"]
    slope = derivative(d, "alpha", 0.0, math.atan(-shy), fz, 1)
    assert slope == pytest.approx(ky * (1.0 + shy**2), rel=1e-5)


# ---------------------------------------------------------------------------------------------
# friction scaling


def test_friction_scales_peaks_simplified():
    # F.7, F.12: friction (λμ, Sec 7.3.1) multiplies D; the slip stiffness K is unchanged
    # (B = K/(C D Fz)).
    base = simple_cfg()
    half = simple_cfg(lambda_mu_x=0.7, lambda_mu_y=0.85)
    for fz in (1500.0, 4000.0):
        for smooth, rel in ((False, 1e-7), (True, 1e-5)):  # smooth: EPS_SLIP^2/(2 sigma*^2)
            p0 = T.peak_values(base, fz, smooth=smooth)
            p1 = T.peak_values(half, fz, smooth=smooth)
            p2 = T.peak_values(base, fz, friction=0.7, smooth=smooth)
            p3 = T.peak_values(half, fz, friction=0.5, smooth=smooth)
            assert p1["mu_x"] == pytest.approx(0.7 * p0["mu_x"], rel=rel)
            assert p1["mu_y"] == pytest.approx(0.85 * p0["mu_y"], rel=rel)
            assert p2["mu_x"] == pytest.approx(0.7 * p0["mu_x"], rel=rel)
            assert p2["mu_y"] == pytest.approx(0.7 * p0["mu_y"], rel=rel)
            assert p3["mu_x"] == pytest.approx(0.35 * p0["mu_x"], rel=rel)
        # slopes at zero slip (smooth only: the exact form is 0/0 there; the regularisation
        # error (B EPS_SLIP)^2 grows as B = K/(C D Fz) grows with falling friction)
        assert p1["Kx"] == pytest.approx(p0["Kx"], rel=1e-5)
        assert p2["Ky"] == pytest.approx(p0["Ky"], rel=1e-5)
        assert p2["Kx"] != pytest.approx(0.7 * p0["Kx"], rel=0.1)


@pytest.mark.parametrize("path", TIR_FILES, ids=lambda p: p.name)
def test_lmux_lmuy_friction_scale_peaks_mf(path):
    # PAC2002: Dx, S_Vx scale with LMUX and Dy, S_Vy with LMUY (4.E13, 4.E18, 4.E23, 4.E29),
    # so the pure-slip peak D + S_V scales in proportion; friction multiplies both.
    fz = read_tir(path).fnomin
    p0 = T.peak_values(MFTyreConfig(model="mf", tir=path), fz)
    p1 = T.peak_values(MFTyreConfig(model="mf", tir=path, scaling={"LMUX": 0.8, "lmuy": 0.9}), fz)
    p2 = T.peak_values(MFTyreConfig(model="mf", tir=path), fz, friction=0.7)
    assert p1["mu_x"] == pytest.approx(0.8 * p0["mu_x"], rel=1e-7)
    assert p1["mu_y"] == pytest.approx(0.9 * p0["mu_y"], rel=1e-7)
    assert p2["mu_x"] == pytest.approx(0.7 * p0["mu_x"], rel=1e-7)
    assert p2["mu_y"] == pytest.approx(0.7 * p0["mu_y"], rel=1e-7)


def test_mf61_uses_degressive_lmux_in_shift():
    # MF 6.1 (4.E8, 4.E18): S_Vx = Fz PVX1 LVX LMUX' with LMUX' = 10 LMUX / (1 + 9 LMUX);
    # PAC2002 uses LMUX itself.
    coeffs = dict(
        PCX1=1.6, PDX1=1.2, PKX1=20.0, PVX1=0.02, PCY1=1.3, PDY1=1.0, PKY1=-15.0, PKY2=1.5, LMUX=0.5
    )
    fz = 4000.0
    for family, lmu in (("MF61", 10 * 0.5 / (1 + 9 * 0.5)), ("PAC2002", 0.5)):
        tir = tir_from_coefficients(coeffs, fnomin=fz, family=family)
        fx = fx_fy(tir, 0.0, 0.0, fz, smooth=False)[0]
        assert fx == pytest.approx(fz * 0.02 * lmu, rel=1e-9)


# ---------------------------------------------------------------------------------------------
# CasADi: SX / MX / float, derivatives, Function


@pytest.mark.parametrize("which", ["slick", "sample.tir", "mf61"])
def test_sx_mx_float_agree_and_derivatives_finite(which):
    if which == "slick":
        cfg = slick()
    elif which == "sample.tir":
        cfg = MFTyreConfig(model="mf", tir=SAMPLE)
    else:
        cfg = mf_equivalent(SIMPLE, family="MF61")
    points = [(0.0, 0.0, 3000.0, 1.0), (0.07, -0.04, 2500.0, 0.85), (-0.3, 0.2, 5000.0, 1.0),
              (0.0, 0.0, 0.0, 1.0), (0.1, 0.1, 1e-3, 0.7), (0.05, 0.02, -200.0, 1.0),
              (-1.0, 0.1, 3000.0, 1.0)]  # fmt: skip
    f = T.build_tyre_function(cfg)
    x = ca.MX.sym("x", 4)
    fmx = ca.Function("tyre_mx", [x], [ca.vertcat(*T.tyre_forces(cfg, x[0], x[1], x[2], x[3]))])
    xs = ca.SX.sym("x", 4)
    F = ca.vertcat(*T.tyre_forces(cfg, xs[0], xs[1], xs[2], xs[3]))
    H = ca.Function(
        "h", [xs], [ca.jacobian(F, xs), ca.hessian(F[0], xs)[0], ca.hessian(F[1], xs)[0]]
    )
    for pt in points:
        fl = np.array(fx_fy(cfg, *pt[:3], pt[3]))
        sx = np.array([float(v) for v in f(*pt)])
        mx = np.asarray(fmx(pt)).ravel()
        assert np.all(np.isfinite(fl))
        np.testing.assert_allclose(sx, fl, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(mx, fl, rtol=1e-12, atol=1e-9)
        for m in H(pt):
            assert np.all(np.isfinite(np.asarray(m)))
    # wheel lift: the force vanishes with the load (smooth floor of width EPS_FZ)
    assert np.all(np.abs(np.array(fx_fy(cfg, 0.1, 0.1, -500.0))) < 1.0)


def test_slip_stiffness_at_zero_slip_simplified():
    # F.5 and F.10 are the slopes at the origin (where the exact form is 0/0); the smoothing
    # must not change them noticeably: (B EPS_SLIP)^2 ~ 1e-5 plus the load floor's
    # EPS_FZ^2 / (4 Fz) = 3e-5 relative at 800 N.
    s = SIMPLE
    cfg = simple_cfg()
    for fz in LOADS:
        dfz = (fz - s["Fz0"]) / s["Fz0"]
        kx = fz * s["pKx1"] * math.exp(s["pKx3"] * dfz)
        ky = s["pKy1"] * s["Fz0"] * math.sin(2 * math.atan(fz / (s["pKy2"] * s["Fz0"])))
        assert derivative(cfg, "kappa", 0.0, 0.0, fz, 0) == pytest.approx(kx, rel=1e-4)
        assert derivative(cfg, "alpha", 0.0, 0.0, fz, 1) == pytest.approx(ky, rel=1e-4)


def test_function_interface_and_map():
    f = T.build_tyre_function(slick())
    assert f.name() == "tyre"
    assert f.name_in() == ["kappa", "alpha", "Fz", "friction"]
    assert f.name_out() == ["Fx", "Fy"]
    assert not f.has_free()
    assert all(f.size_in(i) == (1, 1) for i in range(4))
    f4 = f.map(4)
    k = [0.05, -0.1, 0.0, 0.2]
    a = [0.02, 0.0, -0.1, 0.05]
    fz = [2500.0, 3500.0, 1000.0, 4500.0]
    fr = [1.0, 0.85, 0.7, 1.0]
    out = f4(kappa=ca.DM(k).T, alpha=ca.DM(a).T, Fz=ca.DM(fz).T, friction=ca.DM(fr).T)
    for i in range(4):
        fx, fy = fx_fy(slick(), k[i], a[i], fz[i], fr[i])
        assert float(out["Fx"][i]) == pytest.approx(fx, rel=1e-12, abs=1e-12)
        assert float(out["Fy"][i]) == pytest.approx(fy, rel=1e-12, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# shipped racing slick: the targets of docs/tyre.md


def test_racing_slick_targets():
    # App. F behaviours (i)-(iii): friction falls with load, the peaks move (kappa* up,
    # alpha* down, Sec F / Figs F.1-F.2), slip stiffness per unit load falls.  Sec 5.2
    # (ay ~ 14.5 m/s^2 for the 1200 kg car) motivates mu ~ 1.5-1.7 at the 3 kN reference load.
    cfg = slick()
    pv = {fz: T.peak_values(cfg, fz) for fz in (500.0, 1500.0, 3000.0, 4500.0, 6000.0)}
    for key in ("mu_x", "mu_y"):
        assert 1.5 <= pv[3000.0][key] <= 1.7
        slope = (pv[4500.0][key] - pv[3000.0][key]) / 1.5
        assert -0.15 <= slope <= -0.02
    loads = sorted(pv)
    for lo, hi in itertools.pairwise(loads):
        assert pv[hi]["mu_x"] < pv[lo]["mu_x"] and pv[hi]["mu_y"] < pv[lo]["mu_y"]
        assert pv[hi]["kappa_peak"] > pv[lo]["kappa_peak"]
        assert pv[hi]["alpha_peak"] < pv[lo]["alpha_peak"]
        assert pv[hi]["Kx"] / hi < pv[lo]["Kx"] / lo
        assert pv[hi]["Ky"] / hi < pv[lo]["Ky"] / lo
    for p in pv.values():
        assert 0.06 <= p["kappa_peak"] <= 0.15
        assert 5.0 <= p["alpha_peak_deg"] <= 9.0


# ---------------------------------------------------------------------------------------------
# .tir reader / writer


def test_sample_tir_round_trip(tmp_path):
    d = read_tir(SAMPLE)
    assert d.family == "PAC2002" and d.fnomin == 3800.0 and d.unloaded_radius == 0.376
    assert d.longvl == 16.7 and d.tyreside == "LEFT" and d.defaulted == ()
    assert d.coefficients["PKY1"] == -12.536 and d.coefficients["PVX1"] == -9.9052e-006
    out = write_tir(d, tmp_path / "copy.tir")
    d2 = read_tir(out)
    assert dict(d2.coefficients) == dict(d.coefficients)
    assert d2.sections == d.sections
    assert (d2.fnomin, d2.unloaded_radius, d2.longvl, d2.family, d2.tyreside) == (
        d.fnomin,
        d.unloaded_radius,
        d.longvl,
        d.family,
        d.tyreside,
    )
    # scaling overrides are written too
    d3 = read_tir(write_tir(d.with_scaling({"LMUX": 0.93, "LKYC": 0.5}), tmp_path / "s.tir"))
    assert d3.coefficients["LMUX"] == 0.93 and d3.coefficients["LKYC"] == 0.5
    # and an in-memory set with defaults round-trips (defaults re-applied identically)
    m = mf_equivalent(SIMPLE, family="MF61")
    m2 = read_tir(write_tir(m, tmp_path / "m.tir"))
    assert dict(m2.coefficients) == dict(m.coefficients)
    assert m2.defaulted == m.defaulted and m2.family == "MF61"


def test_reader_parses_syntax_variants():
    text = """
$ comment line
! another
[UNITS]
length = 'millimeter'   $ lower-case name, mm
FORCE = "newton"
[MODEL]
FITTYP = 61  ! MF 6.1
TYRESIDE = RIGHT
[DIMENSION]
UNLOADED_RADIUS = 310.0
[VERTICAL]
FNOMIN = 4.0e3
[SHAPE]
{radial width}
 1.0 0.0
 0.9 1.0
[LONGITUDINAL_COEFFICIENTS]
pcx1 = 1.6 $ shape
PDX1=1.2
PKX1 = 20
[LATERAL_COEFFICIENTS]
PCY1 = 1.3
PDY1 = 1.0
PKY1 = -15
PKY2 = 1.5
"""
    d = parse_tir(text)
    assert d.family == "MF61" and d.fittyp == 61 and d.tyreside == "RIGHT"
    assert d.unloaded_radius == pytest.approx(0.31)
    assert d.coefficients["PCX1"] == 1.6 and d.coefficients["PKX1"] == 20.0
    assert d.coefficients["PKY4"] == 2.0 and "PKY4" in d.defaulted  # MF 6.1 neutral value
    assert d.coefficients["LMUX"] == 1.0 and "LMUX" in d.defaulted
    assert "PHY3" not in d.defaulted  # PAC2002-only coefficient
    assert d.sections[4].table == ((1.0, 0.0), (0.9, 1.0))


def test_reader_errors_name_file_and_coefficient(tmp_path):
    text = SAMPLE.read_text().splitlines()
    missing = tmp_path / "missing.tir"
    missing.write_text("\n".join(ln for ln in text if not ln.startswith("PKY1")))
    with pytest.raises(TirError, match=r"missing\.tir.*PKY1"):
        read_tir(missing)
    bad = tmp_path / "bad.tir"
    lines = list(text)
    idx = next(i for i, ln in enumerate(lines) if ln.startswith("PDY1"))
    lines[idx] = "PDY1  0.94002   $ the '=' is missing"
    bad.write_text("\n".join(lines))
    with pytest.raises(TirError, match=rf"bad\.tir:{idx + 1}: malformed line"):
        read_tir(bad)
    lines[idx] = "PDY1 = 0.9.4"
    bad.write_text("\n".join(lines))
    with pytest.raises(TirError, match=rf"bad\.tir:{idx + 1}: malformed"):
        read_tir(bad)
    dup = tmp_path / "dup.tir"
    dup.write_text(SAMPLE.read_text() + "\n[EXTRA]\nPCX1 = 1.0\n")
    with pytest.raises(TirError, match=r"dup\.tir:\d+: PCX1 given twice"):
        read_tir(dup)
    with pytest.raises(TirError, match="not supported"):
        parse_tir("[UNITS]\nFORCE = 'pound_force'\n")


# ---------------------------------------------------------------------------------------------
# config schema


def test_config_union_and_errors(tmp_path):
    assert isinstance(slick(), SimplifiedTyreConfig)
    mf = ADAPTER.validate_python({"model": "mf", "tir": str(SAMPLE), "scaling": {"lmux": 0.9}})
    assert isinstance(mf, MFTyreConfig) and mf.tir.is_absolute()
    assert mf.tir_data.coefficients["LMUX"] == 0.9 and mf.scaling == {"LMUX": 0.9}
    short = ADAPTER.validate_python(str(SAMPLE))  # a bare .tir path means model: mf
    assert isinstance(short, MFTyreConfig)

    def error(data) -> tuple[tuple, str]:
        with pytest.raises(ValidationError) as exc:
            ADAPTER.validate_python(data)
        err = exc.value.errors()[0]
        return err["loc"], err["msg"]

    loc, msg = error({"model": "mf", "tir": str(tmp_path / "nope.tir")})
    assert loc[-1] == "tir" and "file not found" in msg
    bad = tmp_path / "bad.tir"
    bad.write_text("[MODEL]\nUSE_MODE 4\n")
    loc, msg = error({"model": "mf", "tir": str(bad)})
    assert loc[-1] == "tir" and "bad.tir:2: malformed line" in msg
    loc, msg = error({"model": "mf", "tir": str(SAMPLE), "scaling": {"LMUZ": 1.0}})
    assert loc[-1] == "scaling" and "LMUZ" in msg and all(n in msg for n in SCALING_NAMES)
    loc, msg = error({**SIMPLE, "pKy1": -25.0})
    assert loc[-1] == "pKy1"
    loc, msg = error({**SIMPLE, "pDx2": -0.8})  # mu_x = 1.5 - 0.8*2 < 0 at 3*Fz0
    assert "pDx1 + pDx2*dfz must stay positive" in msg and "dfz = 2" in msg
    loc, msg = error({**SIMPLE, "pKx2": 1.0})
    assert loc[-1] == "pKx2"  # unknown key (extra='forbid')
    loc, msg = error({"model": "magic"})
    assert "magic" in msg


def test_describe_rows():
    rows = slick().describe() + T.peak_rows(slick())  # check lists the model's peaks after
    names = [r[0] for r in rows]
    assert "tyre.pKy1" in names and all(len(r) == 3 for r in rows)
    mu = dict((r[0], r[1]) for r in rows)["tyre.peak mu_y @ 3000 N"]
    assert mu == pytest.approx(slick().pDy1, abs=1e-4)  # = pDy1 at Fz = Fz0 (F.12)
    rows = MFTyreConfig(model="mf", tir=SAMPLE).describe()
    assert ("tyre.FNOMIN", 3800.0, "N") in rows


def test_the_real_tir_files_are_there():
    # The parametrised tests above run on these; an empty list would silently skip them.
    assert {p.name for p in TIR_FILES} == {"Sedan_Pac02Tire.tir", "mf_185_80R14.tir"}
