"""Named NLP parameters (lsd_ocp/models/parameters.py): a layout packs and reads by name, and
the QSS problems are laid out by theirs (the feasibility NLP is the slice-form GG NLP at
rho = ay, ax_c = ax, addressed by name on both sides)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import CONFIGS

from lsd_ocp.api.car import Car
from lsd_ocp.models.build import build_models
from lsd_ocp.models.parameters import ParameterLayout
from lsd_ocp.ocp.parameters import MODEL_PARAMETERS
from lsd_ocp.qss.gg_problem import GG_PARAMETERS, build_gg_problem
from lsd_ocp.qss.grid import FEASIBILITY_PARAMETERS, FeasibilitySolver

LAYOUT = ParameterLayout((("friction", 1), ("kappa", 3), ("h", 1)))
VALUES = {"friction": 0.85, "kappa": [0.01, -0.02, 0.03], "h": 2.5}


def test_pack_then_read_by_name_round_trips():
    v = LAYOUT.pack(VALUES)
    assert v.shape == (LAYOUT.size,) == (5,)
    assert LAYOUT.get(v, "friction") == 0.85 and LAYOUT.get(v, "h") == 2.5
    np.testing.assert_array_equal(LAYOUT.get(v, "kappa"), VALUES["kappa"])
    parts = LAYOUT.split(v)
    assert list(parts) == ["friction", "kappa", "h"]
    np.testing.assert_array_equal(np.concatenate([np.ravel(p) for p in parts.values()]), v)


def test_the_order_of_the_names_is_the_layouts_not_the_callers():
    a = LAYOUT.pack(h=2.5, kappa=VALUES["kappa"], friction=0.85)
    np.testing.assert_array_equal(a, LAYOUT.pack(VALUES))
    swapped = ParameterLayout((("h", 1), ("kappa", 3), ("friction", 1)))
    b = swapped.pack(VALUES)
    assert not np.array_equal(a, b)
    for name in LAYOUT.names:
        np.testing.assert_array_equal(LAYOUT.get(a, name), swapped.get(b, name))


def test_symbolic_stack_and_get_agree_with_the_numeric_pack():
    p = ca.SX.sym("p", LAYOUT.size)
    f = ca.Function("f", [p], [LAYOUT.stack({n: LAYOUT.get(p, n) for n in LAYOUT.names}),
                               LAYOUT.get(p, "friction") * LAYOUT.get(p, "h")])
    v = LAYOUT.pack(VALUES)
    same, prod = f(v)
    np.testing.assert_array_equal(np.ravel(same), v)
    assert float(prod) == 0.85 * 2.5
    np.testing.assert_array_equal(np.ravel(ca.evalf(LAYOUT.stack(VALUES))), v)


@pytest.mark.parametrize("kw, needle", [
    ({"friction": 1.0, "kappa": [0, 0, 0]}, "missing: h"),
    ({**VALUES, "mu": 1.0}, "unknown: mu"),
])
def test_pack_and_stack_name_exactly_the_layout(kw, needle):
    for build in (LAYOUT.pack, LAYOUT.stack):
        with pytest.raises(KeyError, match=needle):
            build(kw)
    with pytest.raises(KeyError, match="no parameter 'lam'"):
        LAYOUT.get(np.zeros(LAYOUT.size), "lam")


def test_ocp_model_layout_is_the_prefix_of_an_extended_one():
    nlp = MODEL_PARAMETERS.extended(("h", 1), ("kappa", 4))
    assert nlp.prefix(MODEL_PARAMETERS) == slice(0, MODEL_PARAMETERS.size)
    assert nlp.slice("friction") == MODEL_PARAMETERS.slice("friction")
    with pytest.raises(ValueError, match="not the prefix"):
        LAYOUT.prefix(MODEL_PARAMETERS)


@pytest.fixture(scope="module")
def open_models():
    car = Car.load(CONFIGS / "rwd_touring_car.yaml").with_diff("open")
    return build_models(car.config)


def test_qss_problems_carry_their_layouts(open_models):
    vm, tyre = open_models
    gg = build_gg_problem(vm, tyre)
    fs = FeasibilitySolver(vm, tyre)
    for problem, layout in ((gg, GG_PARAMETERS), (fs.problem, FEASIBILITY_PARAMETERS)):
        assert problem.meta["parameters"] == layout
        assert problem.p_names == layout.names and problem.p.numel() == layout.size
    assert "friction" in GG_PARAMETERS and "friction" in FEASIBILITY_PARAMETERS


def test_feasibility_nlp_is_the_slice_gg_nlp_by_name(open_models):
    # the same point through both NLPs: the feasibility vector [U, ax, ay, friction] against
    # the slice-form GG vector with ax_c = ax (theta unused) and rho = ay appended to z
    vm, tyre = open_models
    fs = FeasibilitySolver(vm, tyre)
    base = fs.problem.meta["gg_problem"]
    U, ax, ay, friction = 25.0, -1.5, 5.0, 0.9
    sol = fs.solve_point(U, ax, ay, friction)
    assert sol.success
    p_feas = fs.parameters(U, ax, ay, friction)
    assert FEASIBILITY_PARAMETERS.get(p_feas, "ay") == ay
    p_gg = GG_PARAMETERS.pack(U=U, theta=1.234, ax_c=ax, friction=friction)
    z_gg = np.r_[sol.z, ay / base.meta["scale"][-1]]
    g_feas = ca.Function("g", [fs.problem.z, fs.problem.p], [fs.problem.g])(sol.z, p_feas)
    g_gg = ca.Function("g", [base.z, base.p], [base.g])(z_gg, p_gg)
    np.testing.assert_allclose(np.ravel(g_feas), np.ravel(g_gg), rtol=1e-12, atol=1e-12)
    outs = fs.problem.unpack(sol.z, p_feas)
    outs_gg = base.unpack(z_gg, p_gg)
    for a, b in zip(outs, outs_gg, strict=True):
        np.testing.assert_allclose(np.ravel(a), np.ravel(b), rtol=1e-12, atol=1e-12)
    assert float(outs[0]) == pytest.approx(ax) and float(outs[1]) == pytest.approx(ay)
