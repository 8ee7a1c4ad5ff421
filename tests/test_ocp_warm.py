"""Primal-dual warm starts of the transient OCP (lsd_ocp/ocp/warm.py; issue 5).

The multiplier transfer is checked without solving (identity on the same problem, the locked
axle's speed split between the two driven wheels, densities rescaled by the mesh step), then on
solves: a finer mesh started from a converged coarse one reaches the direct solution in a
fraction of its iterations, and a warm start that fails is retried cold.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.config.track_file import load_lap_config
from lsd_ocp.ocp.guess import guess_from_profile, simple_profile
from lsd_ocp.ocp.problem import build_problem, mesh
from lsd_ocp.ocp.strategy import _solve
from lsd_ocp.ocp.strategy import ocp_model as _models
from lsd_ocp.ocp.warm import transfer_multipliers


@pytest.fixture(scope="module")
def bend():
    cfg, _ = load_lap_config(ROOT / "tracks" / "bend_90.yaml")
    return cfg.vehicle, cfg.source.build(cfg.name)


def _problem(bend, mode, step):
    car, track = bend
    st = TransientSettings(step=step, guess="simple", derivatives="virtual", mesh_sequence=[])
    model = _models(car, mode, st)
    s_nodes, s_c, _ = mesh(track, st)
    guess = guess_from_profile(model, simple_profile(track, car), track, s_nodes, s_c)
    return build_problem(model, track, st, guess)


def _random(prob, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=prob.n_variables), rng.normal(size=prob.n_constraints)


def test_transfer_onto_the_same_problem_is_the_identity(bend):
    prob = _problem(bend, "optimal", 6.0)
    lx, lg = _random(prob)
    lx2, lg2 = transfer_multipliers(prob, lx, lg, prob)
    assert np.allclose(lx2, lx, rtol=1e-12, atol=1e-12)
    assert np.allclose(lg2, lg, rtol=1e-12, atol=1e-12)


def test_locked_axle_multipliers_split_between_the_driven_wheels(bend):
    """The locked axle's speed equation is the mean of the two wheels' equations, so each wheel
    takes half its multiplier; T_mag (absent from the locked problem) gets none."""
    src, dst = _problem(bend, "locked", 6.0), _problem(bend, "optimal", 6.0)
    lx, lg = _random(src, 1)
    lx2, lg2 = transfer_multipliers(src, lx, lg, dst)
    ms, md, d = src.model, dst.model, src.colloc.degree
    def_s = lg[src.g_blocks["defect"]].reshape(ms.n_z, -1, order="F")
    def_d = lg2[dst.g_blocks["defect"]].reshape(md.n_z, -1, order="F")
    assert def_d.shape[1] == src.N * d
    for name in ("omega3", "omega4"):
        assert np.allclose(def_d[md.index(name)], 0.5 * def_s[ms.index("omega34")])
    for name in ("U", "r", "Fz1", "n", "gamma_t"):
        assert np.allclose(def_d[md.index(name)], def_s[ms.index(name)])
    assert np.all(def_d[md.index("T_mag")] == 0.0)
    xn_s = lx[:ms.n_z * (src.N + 1)].reshape(ms.n_z, -1, order="F")
    xn_d = lx2[:md.n_z * (dst.N + 1)].reshape(md.n_z, -1, order="F")
    assert np.allclose(xn_d[md.index("omega4")], 0.5 * xn_s[ms.index("omega34")])
    assert np.allclose(xn_d[md.index("delta")], xn_s[ms.index("delta")])
    assert np.all(xn_d[md.index("T_mag")] == 0.0)
    assert np.allclose(lg2[dst.g_blocks["path"]], lg[src.g_blocks["path"]])
    assert np.allclose(lg2[dst.g_blocks["boundary"]], lg[src.g_blocks["boundary"]])


def test_densities_are_rescaled_by_the_mesh_step(bend):
    """A multiplier field that samples a smooth density (defects and path rows ~ h B_j p(s),
    continuity ~ p(s)) keeps its density on a finer mesh."""
    src, dst = _problem(bend, "locked", 6.0), _problem(bend, "locked", 2.0)
    w_s = np.tile(src.colloc.B, src.N) * src.h
    w_d = np.tile(dst.colloc.B, dst.N) * dst.h
    p = lambda s: 1.0 + 0.01 * s  # noqa: E731 -- a linear density is interpolated exactly
    lg = np.zeros(src.n_constraints)
    nz = src.model.n_z
    lg[src.g_blocks["defect"]] = np.repeat(p(src.s_colloc.ravel()) * w_s, nz)
    lg[src.g_blocks["continuity"]] = np.repeat(p(src.s_nodes[1:]), nz)
    _, lg2 = transfer_multipliers(src, np.zeros(src.n_variables), lg, dst)
    # inside the source's first and last collocation point (the density is held constant
    # beyond them on an open track)
    sc = dst.s_colloc.ravel()
    inside = np.repeat((sc >= src.s_colloc.min()) & (sc <= src.s_colloc.max()), nz)
    want = np.repeat(p(sc) * w_d, nz)
    assert inside.mean() > 0.9
    assert np.allclose(lg2[dst.g_blocks["defect"]][inside], want[inside], rtol=1e-12)
    sn = dst.s_nodes[1:]
    inside_n = np.repeat(sn >= src.s_nodes[1], nz)
    assert np.allclose(lg2[dst.g_blocks["continuity"]][inside_n],
                       np.repeat(p(sn), nz)[inside_n], rtol=1e-12)
    assert dst.h == pytest.approx(src.h / 3, rel=0.02)


def test_transfer_rejects_another_collocation(bend):
    car, track = bend
    a = _problem(bend, "locked", 6.0)
    st = TransientSettings(step=6.0, guess="simple", degree=2, derivatives="virtual",
                           mesh_sequence=[])
    model = _models(car, "locked", st)
    s_nodes, s_c, _ = mesh(track, st)
    b = build_problem(model, track, st,
                      guess_from_profile(model, simple_profile(track, car), track, s_nodes, s_c))
    with pytest.raises(ValueError, match="same collocation"):
        transfer_multipliers(a, *_random(a), b)


@pytest.fixture(scope="module")
def direct_and_sequenced(bend):
    car, track = bend
    st = TransientSettings(step=2.0, guess="simple", mesh_sequence=[])
    direct = _solve(car, track, st, "locked", 1.0, lambda _m: None)[0]
    seq = _solve(car, track, st.model_copy(update={"mesh_sequence": [4.0]}), "locked", 1.0,
                 lambda _m: None)[0]
    return direct, seq


def test_warm_started_fine_mesh_reaches_the_direct_solution(direct_and_sequenced):
    """90-degree bend, locked axle: the 2 m problem started from the converged 4 m solution and
    its multipliers reaches the direct 2 m solve's time (to solver tolerance) in under a third
    of the direct solve's iterations (a primal-only start took more iterations than the direct
    solve, docs/ocp.md)."""
    direct, seq = direct_and_sequenced
    assert direct.converged and seq.converged
    assert seq.attrs["warm_start"] == "4 m solution"
    assert not seq.attrs["warm_start_failed"]
    assert seq.lap_time == pytest.approx(direct.lap_time, rel=3e-4)
    assert seq.attrs["stage_iterations"] < direct.iterations / 3


def test_failed_warm_start_is_retried_cold(bend, monkeypatch):
    """A warm start that does not converge (here: cut to one iteration) is solved again from
    the same primal point with IPOPT's default start, and the file says so."""
    import lsd_ocp.ocp.solve as solve_mod

    real = solve_mod.solve

    def one_iteration_when_warm(problem, ipopt, **kw):
        if kw.get("warm"):
            ipopt = ipopt.model_copy(update={"max_iter": 1})
        return real(problem, ipopt, **kw)

    monkeypatch.setattr(solve_mod, "solve", one_iteration_when_warm)
    car, track = bend
    st = TransientSettings(step=6.0, guess="simple", mesh_sequence=[12.0])
    msgs: list[str] = []
    res = _solve(car, track, st, "open", 1.0, msgs.append)[0]
    assert res.converged, res.ipopt_status
    assert res.attrs["warm_start_failed"]
    assert any("warm start did not converge" in m for m in msgs)


def test_solver_cache_keeps_small_structures_and_drops_the_oldest():
    """The NLP/solver caches keep the meshes of a sequence while they are small, and drop the
    least recently used structures once the total would pass the variable budget."""
    from lsd_ocp.cache import BUDGETS, Cache

    assert BUDGETS["ocp_nlp"] == BUDGETS["ocp_solver"] == 50_000
    cache = Cache({"ocp_solver": 100})  # structure = group, weighed by its variables

    def structures():
        return cache.groups("ocp_solver")

    def entries():
        return cache.stats()["ocp_solver"].entries

    cache.put("ocp_solver", "cold", 1, group=("a",), size=30)
    cache.put("ocp_solver", "warm", 2, group=("a",), size=30)
    cache.put("ocp_solver", "cold", 3, group=("b",), size=30)  # 30 + 30 <= 100: none dropped
    assert entries() == 3
    assert (cache.get("ocp_solver", "warm", group=("a",)) == 2
            and cache.get("ocp_solver", "cold", group=("b",)) == 3)  # b used last
    cache.put("ocp_solver", "cold", 4, group=("c",), size=60)  # a + b + c = 120: a goes
    assert structures() == [("b",), ("c",)]
    assert cache.get("ocp_solver", "cold", group=("a",)) is None  # both entries of a went
    cache.put("ocp_solver", "cold", 5, group=("d",), size=200)  # too big alone: the rest go
    assert structures() == [("d",)] and entries() == 1
