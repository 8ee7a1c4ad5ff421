"""The JIT compiler front end with its object cache (lsd_ocp/ocp/_jitcc.py).

A fake compiler (a shell script that copies the source to the object and logs each call)
shows what is compiled and what is fetched; one real CasADi JIT Function checks that objects
from the cache evaluate like freshly compiled ones.
"""

from __future__ import annotations

import os
import stat

import casadi as ca
import pytest

from lsd_ocp.ocp import _jitcc
from lsd_ocp.ocp.backend import compiler_available


@pytest.fixture
def fake_cc(tmp_path):
    log = tmp_path / "calls.log"
    cc = tmp_path / "fakecc"
    # last two arguments are "-o OUT"; the source is the argument that ends in .c
    cc.write_text("#!/bin/sh\n"
                  f'echo "$@" >> "{log}"\n'
                  'for a in "$@"; do case "$a" in *.c) src="$a";; esac; done\n'
                  'for a in "$@"; do out="$a"; done\n'
                  'if [ -n "$src" ]; then cat "$src" > "$out"; fi\n')
    cc.chmod(cc.stat().st_mode | stat.S_IEXEC)
    return cc, log


def _compile(cc, src, out):
    return _jitcc.main([str(cc), "-O1", "-fPIC", "-c", str(src), "-o", str(out)])


def test_second_compile_of_the_same_source_is_fetched(tmp_path, fake_cc, monkeypatch):
    cc, log = fake_cc
    monkeypatch.setenv("LSD_OCP_JIT_CACHE", str(tmp_path / "cache"))
    src = tmp_path / "a.c"
    src.write_text("int f(void) { return 1; }\n")
    assert _compile(cc, src, tmp_path / "a1.o") == 0
    assert _compile(cc, src, tmp_path / "a2.o") == 0
    assert len(log.read_text().splitlines()) == 1  # one real compile
    assert (tmp_path / "a2.o").read_bytes() == src.read_bytes()
    # another source, or other flags, is compiled again
    src.write_text("int f(void) { return 2; }\n")
    assert _compile(cc, src, tmp_path / "b.o") == 0
    assert _jitcc.main([str(cc), "-O2", "-fPIC", "-c", str(src), "-o",
                        str(tmp_path / "c.o")]) == 0
    assert len(log.read_text().splitlines()) == 3
    assert (tmp_path / "b.o").read_bytes() == src.read_bytes()
    assert not list((tmp_path / "cache").glob("*.tmp"))


def test_link_step_and_failures_pass_through(tmp_path, fake_cc, monkeypatch):
    cc, log = fake_cc
    monkeypatch.setenv("LSD_OCP_JIT_CACHE", str(tmp_path / "cache"))
    obj = tmp_path / "x.o"
    obj.write_text("obj")
    assert _jitcc.main([str(cc), str(obj), "-o", str(tmp_path / "x.so"), "-shared"]) == 0
    assert "-shared" in log.read_text()
    # a failing compiler returns its code and stores nothing
    bad = tmp_path / "badcc"
    bad.write_text("#!/bin/sh\nexit 3\n")
    bad.chmod(bad.stat().st_mode | stat.S_IEXEC)
    src = tmp_path / "y.c"
    src.write_text("int g;\n")
    assert _jitcc.main([str(bad), "-c", str(src), "-o", str(tmp_path / "y.o")]) == 3
    assert not list((tmp_path / "cache").glob("*.o"))
    assert _jitcc.main([]) == 2


def test_unusable_cache_still_compiles(tmp_path, fake_cc, monkeypatch):
    cc, log = fake_cc
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("LSD_OCP_JIT_CACHE", str(blocker / "cache"))
    src = tmp_path / "z.c"
    src.write_text("int h;\n")
    assert _compile(cc, src, tmp_path / "z.o") == 0
    assert (tmp_path / "z.o").read_bytes() == src.read_bytes()
    assert len(log.read_text().splitlines()) == 1


def test_prune_keeps_the_most_recent_objects(tmp_path, monkeypatch):
    monkeypatch.setattr(_jitcc, "MAX_BYTES", 250)
    for i in range(5):
        p = tmp_path / f"{i}.o"
        p.write_bytes(b"x" * 100)
        os.utime(p, (1000 + i, 1000 + i))
    _jitcc._prune(tmp_path)
    assert sorted(p.name for p in tmp_path.glob("*.o")) == ["3.o", "4.o"]


def test_cached_jit_function_evaluates_like_a_fresh_one(tmp_path, monkeypatch):
    from lsd_ocp.ocp.problem import jit_options

    assert compiler_available(), "the JIT back end needs gcc or cc (README)"
    monkeypatch.setenv("LSD_OCP_JIT_CACHE", str(tmp_path / "cache"))
    x = ca.SX.sym("x", 2)
    expr = ca.vertcat(ca.sin(x[0]) * x[1], ca.exp(x[1]) - x[0] ** 3)
    vals = []
    for _ in range(2):  # the second Function is built from the cached objects
        f = ca.Function("lsd_ocp_cache_probe", [x], [expr, ca.jacobian(expr, x)], jit_options())
        vals.append([f([0.3, -1.2])[k].full() for k in range(2)])
    assert len(list((tmp_path / "cache").glob("*.o"))) >= 1
    ref = ca.Function("ref", [x], [expr, ca.jacobian(expr, x)])([0.3, -1.2])
    for v in vals:
        for k in range(2):
            assert v[k] == pytest.approx(ref[k].full(), rel=1e-14)
