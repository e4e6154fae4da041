"""xarray, with its checks for dask arrays made lazy: dask is imported when something uses it, not before.

When dask is installed, xarray imports it (and ``distributed``, and through
``dask.array`` parts of scipy) the first time a Dataset is built or written,
even if no dask object exists: three of its checks import dask to answer
"is this a dask object?" or "which dask scheduler is active?" (xarray 2026.9):

- ``pycompat.array_type("dask")``, asked by ``as_compatible_data`` for every
  new Variable, imports ``dask.array`` (with scipy.sparse and scipy.fft);
- ``namedarray.utils.is_dask_collection``, asked when an index is built, imports ``dask.base``;
- ``backends.locks.get_dask_scheduler``, asked by every ``to_netcdf``, imports
  ``dask`` and then ``distributed`` (to look for a client).

In a fresh process that is about 0.5 s on top of a small sweep that computes in
milliseconds. The answers do not need the import: an object can only be a dask
array if ``dask.array`` has been imported, a dask collection if ``dask`` has, and
no dask scheduler is active before dask is imported. Importing this module
wraps the three checks to answer from :data:`sys.modules` until then and defer
to xarray's own checks afterwards, so results are the same and dask-backed data
work as before (the same idea as unyt's ``isinstance`` check, yt-project/unyt#342).
The wrappers replace the functions in every loaded xarray module that holds them;
if a future xarray lacks one of them, that check is left as it is (only slower).

Only the ``harmonic`` command imports this module, in its own process
(:func:`harmonic.cli.main`): ``import harmonic`` does not change xarray for a
library user's process.

Examples
--------
>>> from harmonic._xarray import xr
>>> xr.Dataset({"a": ("x", [1.0, 2.0])}).a.sum().item()
3.0
>>> lazy_dask_checks() >= 0
True
"""

from __future__ import annotations

import functools
import sys

import xarray as xr

__all__ = ["xr", "lazy_dask_checks"]


def _lazy_array_type(original):
    @functools.wraps(original)
    def array_type(mod):
        if mod == "dask" and "dask.array" not in sys.modules:
            return ()                   # no dask array can exist before dask.array is imported
        return original(mod)

    return array_type


def _lazy_is_dask_collection(original):
    @functools.wraps(original)
    def is_dask_collection(x) -> bool:
        return "dask" in sys.modules and original(x)

    return is_dask_collection


def _lazy_get_dask_scheduler(original):
    @functools.wraps(original)
    def get_dask_scheduler(get=None, collection=None):
        if "dask" not in sys.modules:
            return None                 # xarray's own answer when no scheduler is active
        return original(get, collection)

    return get_dask_scheduler


_WRAPPERS = {
    ("xarray.namedarray.pycompat", "array_type"): _lazy_array_type,
    ("xarray.namedarray.utils", "is_dask_collection"): _lazy_is_dask_collection,
    ("xarray.backends.locks", "get_dask_scheduler"): _lazy_get_dask_scheduler,
}


def lazy_dask_checks() -> int:
    """Wrap xarray's three dask checks (see the module docstring); returns how many references were replaced.

    Idempotent: a second call replaces nothing.
    """
    replaced = 0
    xarray_modules = [m for name, m in list(sys.modules.items()) if name.split(".")[0] == "xarray" and m is not None]
    for (home, name), wrap in _WRAPPERS.items():
        original = getattr(sys.modules.get(home), name, None)
        if original is None or getattr(original, "_harmonic_lazy", False):
            continue
        wrapper = wrap(original)
        wrapper._harmonic_lazy = True
        for module in xarray_modules:
            if getattr(module, name, None) is original:
                setattr(module, name, wrapper)
                replaced += 1
    return replaced


lazy_dask_checks()
