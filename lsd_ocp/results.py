"""Result files: named arrays with units <-> HDF5, written atomically.

Layout (netCDF4/CF-like, plain h5py):

* root attributes ``lsd_ocp_version``, ``casadi_version``, ``ipopt_version``, ``created``
  (ISO 8601 UTC), ``kind`` (which job wrote the file) and, where a config produced the result,
  ``config_yaml`` (the resolved config) and ``config_file``;
* root-level datasets (group name ``"/"``) and one HDF5 group per part of the result;
  every dataset carries a ``units`` attribute (``"1"``
  for dimensionless, as in CF) and, where it has named dimensions, a ``dims`` attribute, with
  the dimension datasets attached as HDF5 dimension scales when they exist in the same group.

Files are written to a temporary file in the target directory and renamed into place, so an
interrupted run never leaves a half-written result.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from lsd_ocp._version import __version__
from lsd_ocp.errors import InputError, LsdOcpError


@dataclass(frozen=True)
class Var:
    """A named array with its units, dimension names and a description."""

    data: Any
    units: str = "1"
    dims: tuple[str, ...] = ()
    description: str = ""


@dataclass
class ResultFile:
    """Everything a result file holds, in memory."""

    kind: str
    groups: dict[str, dict[str, Var]] = field(default_factory=dict)
    group_attrs: dict[str, dict[str, Any]] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)


@functools.cache
def ipopt_version() -> str:
    """The version of the IPOPT library bundled with CasADi (from its file name)."""
    import re

    import casadi as ca

    for lib in sorted(Path(ca.__file__).parent.glob("libipopt*")):
        match = re.search(r"(\d+\.\d+\.\d+)", lib.name)
        if match:
            return match.group(1)
    return "unknown"


def provenance() -> dict[str, str]:
    """Versions and creation time stored on every result file."""
    import casadi as ca

    return {
        "lsd_ocp_version": __version__,
        "casadi_version": ca.__version__,
        "ipopt_version": ipopt_version(),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def _to_attr(value: Any) -> Any:
    if value is None:
        return "none"
    if isinstance(value, bool | int | float | str | np.ndarray | np.generic):
        return value
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, list | tuple) and all(isinstance(v, int | float) for v in value):
        return np.asarray(value)
    return str(value)


class WriteError(LsdOcpError):
    """A result file could not be written (full disk, permissions, ...): exit code 1."""

    def __init__(self, path: str | Path, exc: BaseException):
        self.path = Path(path)
        errno_ = getattr(exc, "errno", None)
        reason = os.strerror(errno_) if isinstance(errno_, int) and errno_ else str(exc)
        super().__init__(f"cannot write {path}: {reason or type(exc).__name__}")


def _tmp_name(path: Path) -> Path:
    """A fresh temporary name beside ``path`` that keeps its suffix (``.x.h5.<rand>.tmp.h5``)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}",
                               dir=path.parent)
    os.close(fd)
    return Path(tmp)


class OutputSet:
    """All files of one run, written to temporaries and renamed together by :meth:`commit`.

    While an ``OutputSet`` is active (:func:`transaction`), :func:`write`,
    :func:`save_figure` and :func:`write_text` write to a temporary file beside the target and
    leave the target alone; :meth:`commit` then renames every temporary over its target.  If a
    rename fails, the targets already renamed get their old content back (kept as hard links
    until the end), so the set of files on disk is either all old or all new.  ``inputs``:
    files the run read; a target that is one of them is refused (:class:`InputError`) before
    any rename.
    """

    def __init__(self, inputs: Iterable[str | Path] = ()):
        self.staged: list[tuple[Path, Path]] = []
        self.inputs = [Path(p) for p in inputs]

    def stage(self, path: Path) -> Path:
        """The temporary file to write for ``path`` (registered for :meth:`commit`)."""
        _refuse_input(path, self.inputs, "output")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = _tmp_name(path)
        except OSError as exc:
            raise WriteError(path, exc) from None
        for t, f in self.staged:
            if f == path:  # written twice in one run: the last write wins
                t.unlink(missing_ok=True)
        self.staged = [(t, f) for t, f in self.staged if f != path] + [(tmp, path)]
        return tmp

    def discard(self) -> None:
        """Remove every temporary file; the targets are left as they were."""
        for tmp, _ in self.staged:
            tmp.unlink(missing_ok=True)
        self.staged = []

    def commit(self) -> list[Path]:
        """Rename every temporary over its target (all or nothing); returns the targets."""
        from lsd_ocp import interrupt

        interrupt.check()
        backups: dict[Path, Path] = {}
        done: list[Path] = []
        try:
            for _, final in self.staged:
                if final.is_file():
                    bak = final.with_name(f".{final.name}.{os.getpid()}.bak.tmp")
                    bak.unlink(missing_ok=True)
                    try:
                        os.link(final, bak)
                        backups[final] = bak
                    except OSError:
                        pass  # no hard links here: the rename is still atomic per file
            for tmp, final in self.staged:
                try:
                    os.replace(tmp, final)
                except OSError as exc:
                    raise WriteError(final, exc) from None
                done.append(final)
        except BaseException:
            for final in done:  # put the old files back
                with contextlib.suppress(OSError):
                    if final in backups:
                        os.replace(backups.pop(final), final)
                    else:
                        final.unlink()
            self.discard()
            raise
        finally:
            for bak in backups.values():
                with contextlib.suppress(OSError):
                    bak.unlink()
        out = [f for _, f in self.staged]
        self.staged = []
        return out


#: Directories whose files are not results (kernel and device interfaces).
SYSTEM_DIRS = (Path("/proc"), Path("/sys"), Path("/dev"))


def _same(a: Path, b: Path) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _refuse_input(path: Path, inputs: Iterable[Path], option: str) -> None:
    for inp in inputs:
        if _same(path, inp):
            raise InputError(f"{option}: {path} is an input of this run ({inp}); "
                             "refusing to overwrite it, choose another file")


#: Bytes a staged or backup copy adds to an output's file name (see :func:`_tmp_name`).
TMP_NAME_EXTRA = 24
#: Longest path the system opens, bytes (Linux PATH_MAX, with its NUL).
PATH_MAX = 4096


def _unwritable(path: Path) -> str | None:
    """Why ``path`` cannot be written as a result file, or None."""
    if not path.name or path.name in (".", ".."):
        return "not a file name"
    real = Path(os.path.realpath(path))
    for sysdir in SYSTEM_DIRS:
        if real == sysdir or sysdir in real.parents:
            return f"lies under {sysdir}, which holds no result files"
    if os.path.lexists(path):
        if path.is_dir():
            return "is an existing directory"
        if path.exists() and not path.is_file():
            return "exists and is not a regular file"
    parent = path.parent
    while not os.path.lexists(parent) and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is a file, not a directory"
    try:
        name_max = int(os.pathconf(parent, "PC_NAME_MAX"))
    except (OSError, ValueError):
        name_max = 255
    # the staged copy is named ".<name>.<8 random>.tmp<suffix>" (_tmp_name), a backup
    # ".<name>.<pid>.bak.tmp": both must fit the file system's name limit as well
    room = name_max - TMP_NAME_EXTRA - len(path.suffix.encode())
    for part in path.parts:
        if len(os.fsencode(part)) > name_max:
            return f"a path component is {len(os.fsencode(part))} bytes; the limit is {name_max}"
    if len(os.fsencode(path.name)) > room:
        return (f"the file name is {len(os.fsencode(path.name))} bytes; at most {room} (the "
                f"file system's {name_max}, less room for the staged copy's name)")
    if len(os.fsencode(os.path.abspath(path))) + TMP_NAME_EXTRA >= PATH_MAX:
        return f"the path is longer than {PATH_MAX - TMP_NAME_EXTRA} bytes"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"directory {parent} is not writable"
    if os.path.lexists(path) and not os.access(path, os.W_OK):
        return "is not writable"
    return None


def check_output(
    path: str | Path,
    derived: Iterable[str | Path] = (),
    *,
    option: str = "-o/--output",
    inputs: Iterable[str | Path] = (),
    suffixes: tuple[str, ...] | None = (".h5",),
) -> Path:
    """Check, before any work, that a run can write ``path`` and the files ``derived`` from it.

    Refused, with an :class:`InputError` naming ``option`` and the path: an empty name, a
    suffix not in ``suffixes`` (HDF5 results end in ``.h5``, so that the PNGs named after them
    never collide with them), a path under /proc, /sys or /dev, an existing directory or
    non-regular file, a path through a regular file, a directory that is not writable, two
    outputs with the same name, and any output that is one of ``inputs`` (compared after
    resolving symbolic links, and by inode).  Returns ``path`` as a :class:`Path`.
    """
    if str(path).strip() == "":
        raise InputError(f"{option}: expected a file name, got an empty path")
    if str(path).endswith(("/", os.sep)):
        raise InputError(f"{option}: cannot write {path}: names a directory, not a file")
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputError(f"{option}: {path}: expected a file name ending in "
                         f"{' or '.join(suffixes)}, got {path.suffix or 'no suffix'!r}")
    ins = [Path(p) for p in inputs]
    seen: list[Path] = []
    for out in (path, *(Path(d) for d in derived)):
        why = _unwritable(out)
        if why:
            raise InputError(f"{option}: cannot write {out}: {why}")
        _refuse_input(out, ins, option)
        for other in seen:
            if os.path.realpath(other) == os.path.realpath(out):
                raise InputError(f"{option}: {out}: two outputs of this run have that name")
        seen.append(out)
    return path


_ACTIVE: list[OutputSet] = []


@contextlib.contextmanager
def transaction(inputs: Iterable[str | Path] = ()) -> Iterator[OutputSet]:
    """Stage every file written inside the block; rename them all when it ends normally.

    An exception (or Ctrl-C) inside the block removes the temporaries and leaves every old
    file as it was.  Nested blocks stage into the outermost one.
    """
    if _ACTIVE:
        yield _ACTIVE[-1]
        return
    outs = OutputSet(inputs)
    _ACTIVE.append(outs)
    try:
        yield outs
        _ACTIVE.pop()
        outs.commit()
    except BaseException:
        if _ACTIVE and _ACTIVE[-1] is outs:
            _ACTIVE.pop()
        outs.discard()
        raise


@contextlib.contextmanager
def direct() -> Iterator[None]:
    """Within the block, files are written straight away (scratch files of a verify run)."""
    saved = list(_ACTIVE)
    _ACTIVE.clear()
    try:
        yield
    finally:
        _ACTIVE[:] = saved


@contextlib.contextmanager
def _target(path: Path) -> Iterator[Path]:
    """Yield the temporary file to write for ``path``; staged or renamed into place after.

    Any ``OSError`` (a full disk, a read-only directory, ...) becomes :class:`WriteError`
    naming ``path``; the temporary never survives a failure.
    """
    from lsd_ocp import interrupt

    outs = _ACTIVE[-1] if _ACTIVE else None
    if outs is not None:
        tmp = outs.stage(path)
    else:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = _tmp_name(path)
        except OSError as exc:
            raise WriteError(path, exc) from None
    try:
        try:
            yield tmp
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual file mode
            if outs is None:
                interrupt.check()
                os.replace(tmp, path)
        except OSError as exc:
            raise WriteError(path, exc) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        if outs is not None:
            outs.staged = [(t, f) for t, f in outs.staged if t != tmp]
        raise


def write(path: str | Path, result: ResultFile) -> Path:
    """Write ``result`` to ``path`` atomically (temporary file + rename); returns the path.

    Inside a :func:`transaction` the rename waits for the end of the run.
    """
    path = Path(path)
    with _target(path) as tmp, h5py.File(tmp, "w") as h5:
        for k, v in {**provenance(), "kind": result.kind, **result.attrs}.items():
            h5.attrs[k] = _to_attr(v)
        for gname, variables in result.groups.items():
            grp = h5 if gname in ("", "/") else h5.require_group(gname)
            for k, v in result.group_attrs.get(gname, {}).items():
                grp.attrs[k] = _to_attr(v)
            for vname, var in variables.items():
                _write_var(grp, vname, var)
            _attach_scales(grp, variables)
    return path


def save_figure(fig: Any, path: str | Path, **savefig_kw: Any) -> Path:
    """Save a matplotlib figure like :func:`write` (atomic, staged in a transaction)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    fmt = savefig_kw.pop("format", None) or (path.suffix[1:] or "png")
    try:
        with _target(path) as tmp:
            fig.savefig(tmp, format=fmt, **savefig_kw)
    finally:
        plt.close(fig)
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Write a text file like :func:`write`; returns the file that holds the text now (the
    temporary inside a transaction, which the run may read before it is renamed)."""
    path = Path(path)
    with _target(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return tmp if _ACTIVE and any(t == tmp for t, _ in _ACTIVE[-1].staged) else path


def _write_var(grp: h5py.Group, name: str, var: Var) -> None:
    data = np.asarray(var.data)
    if data.dtype.kind in "OU":
        data = np.asarray(data, dtype=h5py.string_dtype())
    ds = grp.create_dataset(name, data=data)
    ds.attrs["units"] = var.units
    if var.dims:
        if len(var.dims) != data.ndim:
            raise ValueError(f"{name}: {len(var.dims)} dims for a {data.ndim}-d array")
        ds.attrs["dims"] = np.asarray(var.dims, dtype=h5py.string_dtype())
    if var.description:
        ds.attrs["description"] = var.description


def _attach_scales(grp: h5py.Group, variables: Mapping[str, Var]) -> None:
    scales = {n for n, v in variables.items() if v.dims == (n,) and np.asarray(v.data).ndim == 1}
    for n in scales:
        grp[n].make_scale(n)
    for name, var in variables.items():
        for axis, dim in enumerate(var.dims):
            if dim in scales and dim != name:
                grp[name].dims[axis].attach_scale(grp[dim])


def read(path: str | Path) -> ResultFile:
    """Read a file written by :func:`write` back into memory."""
    path = Path(path)
    with h5py.File(path, "r") as h5:
        attrs = {k: _from_attr(v) for k, v in h5.attrs.items()}
        kind = str(attrs.pop("kind", ""))
        out = ResultFile(kind=kind, attrs=attrs)
        groups = [("/", h5)] + [(n, g) for n, g in h5.items() if isinstance(g, h5py.Group)]
        for gname, grp in groups:
            datasets = [(n, d) for n, d in grp.items() if isinstance(d, h5py.Dataset)]
            if gname == "/" and not datasets:
                continue
            if gname != "/":
                out.group_attrs[gname] = {k: _from_attr(v) for k, v in grp.attrs.items()}
            out.groups[gname] = {}
            for vname, ds in datasets:
                data = ds[()]
                if ds.dtype.kind == "O" or h5py.check_string_dtype(ds.dtype) is not None:
                    data = np.asarray(ds.asstr()[()])
                dims = tuple(str(d) for d in _from_attr(ds.attrs.get("dims", np.array([]))))
                out.groups[gname][vname] = Var(
                    data=data,
                    units=str(_from_attr(ds.attrs.get("units", "1"))),
                    dims=dims,
                    description=str(_from_attr(ds.attrs.get("description", ""))),
                )
    return out


def read_checked(path: str | Path) -> ResultFile:
    """:func:`read` for a file a user names: a missing file, a directory or a file that is not
    an lsd-ocp HDF5 result is one :class:`~lsd_ocp.errors.InputError` line naming it."""
    path = Path(path)
    if not path.is_file():
        why = ("is a directory, not a result file" if path.is_dir() else
               "is not a regular file (a FIFO or a device?)" if path.exists() else
               "file not found")
        raise InputError(f"{path}: {why}")
    try:
        return read(path)
    except InputError:
        raise
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InputError(f"{path}: not an lsd-ocp result file (HDF5): {exc}") from None


def _from_attr(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray) and value.dtype.kind in "OS":
        return [v.decode() if isinstance(v, bytes) else str(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value
