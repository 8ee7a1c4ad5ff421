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

import datetime as _dt
import functools
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from lsd_ocp import __version__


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


def write(path: str | Path, result: ResultFile) -> Path:
    """Write ``result`` to ``path`` atomically (temporary file + rename); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as h5:
            for k, v in {**provenance(), "kind": result.kind, **result.attrs}.items():
                h5.attrs[k] = _to_attr(v)
            for gname, variables in result.groups.items():
                grp = h5 if gname in ("", "/") else h5.require_group(gname)
                for k, v in result.group_attrs.get(gname, {}).items():
                    grp.attrs[k] = _to_attr(v)
                for vname, var in variables.items():
                    _write_var(grp, vname, var)
                _attach_scales(grp, variables)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual file mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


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


def _from_attr(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray) and value.dtype.kind in "OS":
        return [v.decode() if isinstance(v, bytes) else str(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value
