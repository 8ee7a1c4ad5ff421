"""The smooth approximations converge to the exact functions and are C2 (lsd_ocp/smooth.py)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from lsd_ocp import smooth

XS = np.linspace(-3.0, 3.0, 61)


@pytest.mark.parametrize(
    ("fn", "exact"),
    [
        (lambda x, e: smooth.smooth_abs(x, e), np.abs),
        (lambda x, e: smooth.smooth_max(x, 0.5, e), lambda x: np.maximum(x, 0.5)),
        (lambda x, e: smooth.smooth_min(x, 0.5, e), lambda x: np.minimum(x, 0.5)),
        (lambda x, e: smooth.smooth_relu(x, e), lambda x: np.maximum(x, 0.0)),
    ],
)
def test_error_bounded_by_eps_and_shrinks(fn, exact):
    errors = []
    for eps in (1e-1, 1e-2, 1e-3):
        err = np.max(np.abs(np.array([float(fn(x, eps)) for x in XS]) - exact(XS)))
        assert err <= eps + 1e-12  # each form's worst-case error is at most its width
        errors.append(err)
    assert errors[0] > errors[1] > errors[2]


def test_sign_and_steps_converge_away_from_zero():
    x = XS[np.abs(XS) > 0.2]
    for eps in (1e-2, 1e-3):
        assert np.allclose([float(smooth.smooth_sign(v, eps)) for v in x], np.sign(x), atol=1e-6)
        assert np.allclose([float(smooth.smooth_step(v, eps)) for v in x], x > 0, atol=1e-6)
    # Thesis step (Eq 3.13, 4.14): 0.5 (1 + sin(atan(g x))) in algebraic form.
    for v in XS:
        assert float(smooth.atan_step(v, 10.0)) == pytest.approx(
            0.5 * (1 + np.sin(np.arctan(10.0 * v))), abs=1e-14
        )


def test_twice_differentiable_at_the_kink():
    x = ca.SX.sym("x")
    for expr in (smooth.smooth_abs(x, 1e-2), smooth.smooth_max(x, 0, 1e-2),
                 smooth.smooth_sign(x, 1e-2)):
        h = ca.Function("h", [x], [ca.hessian(expr, x)[0]])
        values = [float(h(v)) for v in (-1e-3, 0.0, 1e-3)]
        assert all(np.isfinite(values))
