"""How the transient NLP is evaluated: compiled (JIT), CasADi's virtual machine, or expanded.

The NLP maps one SX point model over all collocation points (:mod:`lsd_ocp.ocp.problem`).
IPOPT needs its constraint Jacobian and Lagrangian Hessian every iteration, which CasADi builds
from directional derivatives of that point model.  Three ways to evaluate them:

* ``jit``: the point model and the derivative functions generated from it are compiled to C
  by the system compiler (CasADi's ``shell`` JIT) the first time they are needed.  The code
  size does not grow with the mesh, so compiling costs the same few seconds per differential
  mode on a 100 m manoeuvre and on a 4 km circuit; iterations are the fastest.
* ``virtual``: the same functions run in CasADi's SX virtual machine (no compiler needed;
  derivative evaluations several times slower than ``jit``).
* ``expand``: the whole NLP is expanded to one SX graph before differentiation; evaluation is
  fast but the build time and memory grow with the mesh (3 GiB for the 0.5 m bend).

``auto`` picks ``jit`` when a test compile succeeds, else ``virtual``.
"""

from __future__ import annotations

import functools
import shutil

import casadi as ca

__all__ = ["BACKENDS", "compiler_available", "resolve"]

#: Concrete evaluation back ends.
BACKENDS = ("jit", "virtual", "expand")


@functools.cache
def compiler_available() -> bool:
    """True when CasADi's shell JIT can compile and run a trivial function here."""
    if shutil.which("gcc") is None and shutil.which("cc") is None:
        return False
    from lsd_ocp.ocp.problem import jit_options

    x = ca.SX.sym("x")
    try:
        f = ca.Function("lsd_ocp_jit_probe", [x], [ca.sin(x) * x], jit_options())
        return abs(float(f(0.5)) - 0.5 * 0.479425538604203) < 1e-12
    except RuntimeError:
        return False


def resolve(setting: str) -> str:
    """The back end for a ``derivatives`` setting (``auto`` -> ``jit`` or ``virtual``).

    Raises
    ------
    ValueError
        ``jit`` was asked for but no working C compiler was found.
    """
    if setting == "auto":
        return "jit" if compiler_available() else "virtual"
    if setting == "jit" and not compiler_available():
        raise ValueError("derivatives: 'jit' needs a C compiler (gcc or cc) on PATH; "
                         "use 'virtual' or 'auto'")
    if setting not in BACKENDS:
        raise ValueError(f"derivatives must be auto, {', '.join(BACKENDS)}, got {setting!r}")
    return setting
