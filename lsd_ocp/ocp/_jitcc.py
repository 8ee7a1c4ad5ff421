"""C compiler front end with an on-disk object cache, for CasADi's ``shell`` JIT.

Run as a script (``python _jitcc.py CC ARGS...``; standard library only, so that each call
starts fast): CasADi's shell importer calls it with ``CC FLAGS -fPIC -c SRC.c -o OBJ.o`` and
then links ``OBJ.o``.  A compile call is looked up by the SHA-256 of the generated source, the
flags and the compiler's path: a hit copies the cached object, a miss runs the compiler and
stores its object (written to a temporary name, then renamed, so that concurrent processes
never see half an object).  Every other call (the link step) is passed through.

The generated source depends only on the model (its parameter values are constants in it), so
a second run of the same car, differential mode and settings skips the compiler: ~15 s per
differential mode (docs/ocp.md).  Cache directory: ``$LSD_OCP_JIT_CACHE``, else
``$XDG_CACHE_HOME/lsd_ocp/jit`` or ``~/.cache/lsd_ocp/jit``; the oldest objects beyond
:data:`MAX_BYTES` are removed after each store.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

#: Size above which the least recently used cached objects are deleted [bytes].
MAX_BYTES = 500 * 2**20


def cache_dir() -> Path:
    """The object cache directory (created on first use)."""
    env = os.environ.get("LSD_OCP_JIT_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "lsd_ocp" / "jit"


def _key(argv: list[str], src: str, out: str) -> str:
    h = hashlib.sha256()
    h.update((shutil.which(argv[0]) or argv[0]).encode())
    h.update("\0".join(a for a in argv[1:] if a not in (src, out)).encode())
    h.update(b"\0")
    h.update(Path(src).read_bytes())
    return h.hexdigest()


def _prune(directory: Path) -> None:
    objs = sorted(directory.glob("*.o"), key=lambda p: p.stat().st_atime, reverse=True)
    total = 0
    for p in objs:
        total += p.stat().st_size
        if total > MAX_BYTES:
            p.unlink(missing_ok=True)


def main(argv: list[str]) -> int:
    """Compile (or fetch from the cache) and return the compiler's exit code."""
    if not argv:
        print("usage: _jitcc.py CC ARGS...", file=sys.stderr)
        return 2
    srcs = [a for a in argv[1:] if a.endswith(".c")]
    if "-c" not in argv or "-o" not in argv or len(srcs) != 1:
        return subprocess.call(argv)
    src, out = srcs[0], argv[argv.index("-o") + 1]
    directory = cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        obj = directory / f"{_key(argv, src, out)}.o"
        if obj.is_file():
            shutil.copyfile(obj, out)
            os.utime(obj)  # recently used
            return 0
    except OSError:  # an unusable cache never stops a compile
        return subprocess.call(argv)
    rc = subprocess.call(argv)
    if rc == 0:
        try:
            fd, tmp = tempfile.mkstemp(dir=directory, suffix=".tmp")
            os.close(fd)
            shutil.copyfile(out, tmp)
            os.replace(tmp, obj)
            _prune(directory)
        except OSError:
            pass
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
