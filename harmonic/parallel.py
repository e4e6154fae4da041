"""Chunked execution of the broadcasting kernels: ``xarray.apply_ufunc`` with or without dask.

A design study is one call of a pure kernel over arrays with leading batch axes
(parameter values, samples, frequencies). :func:`apply_kernel` runs such a
kernel through :func:`xarray.apply_ufunc`:

- on numpy-backed inputs, in memory, as a single vectorised call;
- on dask-backed inputs (or when ``chunks`` is given), chunk by chunk with
  ``dask="parallelized"``: every output block is the same kernel applied to the
  matching input blocks, so the study runs unchanged on a local threaded
  scheduler or on a ``dask.distributed`` cluster (the kernel and its keyword
  arguments are pickled to the workers).

dask is an optional extra (``pip install "harmonic[dask]"``); it is imported only
inside the functions that need it, and a missing dask gives a one-line
:class:`~harmonic.errors.HarmonicError`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Mapping, Sequence

import xarray as xr

from .errors import HarmonicError

__all__ = ["is_dask", "require_dask", "normalize_chunks", "apply_kernel", "dask_client", "local_cluster",
           "WORKER_ENVIRON"]

#: Environment of local worker processes, set before they start. glibc serves
#: allocations above ``MALLOC_MMAP_THRESHOLD_`` by fresh ``mmap`` pages, so with the
#: default every chunk's large temporaries (tens of MB) are page-faulted in anew;
#: from the heap they are reused. Measured on the 2-core machine: about 2x the
#: cluster throughput of a 10^5 x 10^3 Monte Carlo (see reports/performance.md).
#: ``HARMONIC_NUM_THREADS=1``: the workers are the parallelism; the compiled steady
#: kernel (all cores by default) must not start threads of its own in each of them.
WORKER_ENVIRON = {"MALLOC_MMAP_THRESHOLD_": 1 << 30, "HARMONIC_NUM_THREADS": 1}


def is_dask(*objects) -> bool:
    """True if any of the DataArrays / Datasets / arrays is dask-backed.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> is_dask(xr.DataArray(np.ones(3)), np.ones(2))
    False
    """
    for obj in objects:
        data = getattr(obj, "data", obj)
        if hasattr(data, "__dask_graph__") and data.__dask_graph__() is not None:
            return True
        if isinstance(obj, xr.Dataset) and any(is_dask(v) for v in obj.data_vars.values()):
            return True
    return False


def require_dask(what: str = "chunks"):
    """Import and return :mod:`dask`, or raise a one-line HarmonicError naming ``what``."""
    try:
        import dask
        import dask.array  # noqa: F401
    except ImportError:
        raise HarmonicError(f"{what}: dask is not installed; install the extra: pip install \"harmonic[dask]\"") \
            from None
    return dask


def normalize_chunks(chunks, dims: Sequence[str]) -> dict[str, int | str]:
    """Chunk sizes per dim from an int (every dim), ``"auto"``, or a mapping {dim: size}.

    Dims not named in a mapping stay in one chunk. Raises HarmonicError for a
    size that is not a positive integer, ``-1`` or ``"auto"``, or for an unknown dim.

    Examples
    --------
    >>> normalize_chunks(100, ["sample", "frequency"])
    {'sample': 100, 'frequency': 100}
    >>> normalize_chunks({"sample": 50}, ["sample", "frequency"])
    {'sample': 50}
    """
    if isinstance(chunks, Mapping):
        out = dict(chunks)
        for dim in out:
            if dim not in dims:
                raise HarmonicError(f"chunks: unknown dim {dim!r} (the study has {', '.join(dims)})")
    else:
        out = {d: chunks for d in dims}
    for dim, size in out.items():
        ok = size == "auto" or (isinstance(size, int) and not isinstance(size, bool) and (size > 0 or size == -1))
        if not ok:
            raise HarmonicError(f"chunks: size for {dim!r} must be a positive int, -1 or 'auto', got {size!r}")
    return out


def apply_kernel(func: Callable, args: Sequence[xr.DataArray], *, core_sizes: Mapping[str, int],
                 dtype=float, kwargs: Mapping | None = None, chunks=None,
                 core_dims: Sequence[Sequence[str]] | None = None) -> xr.DataArray:
    """Apply a broadcasting kernel to DataArrays, in memory or chunk by chunk with dask.

    Parameters
    ----------
    func : callable
        ``func(*arrays, **kwargs) -> ndarray``: takes numpy arrays that broadcast
        against each other over the loop dims (the union of the dims of ``args``,
        in order of first appearance) and returns one array of shape
        ``(*loop_shape, *core_sizes.values())``. Must be picklable (a module-level
        function) to run on a distributed cluster.
    args : sequence of xarray.DataArray
        The inputs; they carry no core dims.
    core_sizes : mapping of str to int, keyword-only
        Names and sizes of the new trailing output dims (e.g. ``{"point": 4}``).
    dtype : numpy dtype or list of them, keyword-only
        Output dtype (needed by dask to build the graph); a list for a kernel that
        returns a tuple of arrays (one per output, each with the ``core_sizes`` dims).
    kwargs : mapping, keyword-only
        Constant keyword arguments for ``func``.
    chunks : None, int, "auto" or mapping, keyword-only
        Chunk the inputs first (see :func:`normalize_chunks`); needs dask. With
        None the inputs are used as they are: dask-backed inputs run chunk by chunk.
    core_dims : sequence of sequence of str, keyword-only
        The trailing dims of each output (default: all of ``core_sizes`` for every output).

    Returns
    -------
    xarray.DataArray or tuple of them
        dims ``(*loop_dims, *core_sizes)``; dask-backed (lazy) when the inputs are.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> def outer(a, b):
    ...     return np.stack([a * b, a + b], axis=-1)
    >>> a = xr.DataArray([1.0, 2.0], dims="a")
    >>> b = xr.DataArray([10.0, 20.0, 30.0], dims="b")
    >>> out = apply_kernel(outer, [a, b], core_sizes={"q": 2})
    >>> out.dims, out.values[1, 2].tolist()
    (('a', 'b', 'q'), [60.0, 32.0])
    """
    args = list(args)
    if chunks is not None:
        require_dask("chunks")
        dims = list(dict.fromkeys(d for a in args for d in a.dims))
        sizes = normalize_chunks(chunks, dims)
        args = [a.chunk({d: sizes[d] for d in a.dims if d in sizes}) if a.ndim else a for a in args]
    lazy = is_dask(*args)
    if lazy:
        require_dask("dask-backed input")
    dtypes = list(dtype) if isinstance(dtype, (list, tuple)) else [dtype]
    return xr.apply_ufunc(
        func, *args,
        kwargs=dict(kwargs or {}),
        input_core_dims=[[] for _ in args],
        output_core_dims=[list(d) for d in core_dims] if core_dims is not None else [list(core_sizes) for _ in dtypes],
        dask="parallelized" if lazy else "forbidden",
        output_dtypes=dtypes,
        dask_gufunc_kwargs={"output_sizes": dict(core_sizes)},
    )


@contextlib.contextmanager
def dask_client(*, workers: int | None = None, scheduler: str | None = None,
                threads_per_worker: int = 1) -> Iterator:
    """A ``dask.distributed`` client for the duration of a ``with`` block.

    Parameters
    ----------
    workers : int, keyword-only
        Start a ``LocalCluster`` with this many worker processes.
    scheduler : str, keyword-only
        Or connect to a running scheduler at this address (``tcp://host:8786``).
    threads_per_worker : int, keyword-only
        Threads per local worker (default 1: the kernels are numpy-bound).

    Yields
    ------
    distributed.Client or None
        None when neither ``workers`` nor ``scheduler`` is given (nothing is started).
    """
    if workers is None and scheduler is None:
        yield None
        return
    if workers is not None and scheduler is not None:
        raise HarmonicError("workers: give --workers or --scheduler, not both")
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise HarmonicError("workers: dask.distributed is not installed; install the extra: "
                            "pip install \"harmonic[dask]\"") from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise HarmonicError(f"scheduler: cannot connect to {scheduler!r}: {exc}".splitlines()[0]) from None
        with client:
            yield client
        return
    if not (isinstance(workers, int) and workers > 0):
        raise HarmonicError(f"workers must be a positive integer, got {workers!r}")
    with local_cluster(workers, threads_per_worker=threads_per_worker) as cluster, Client(cluster) as client:
        yield client


def local_cluster(workers: int, *, threads_per_worker: int = 1):
    """A ``distributed.LocalCluster`` of worker processes with :data:`WORKER_ENVIRON` (no dashboard).

    Use it as a context manager; needs the ``dask`` extra.
    """
    import dask
    from distributed import LocalCluster

    env = {f"distributed.nanny.pre-spawn-environ.{k}": v for k, v in WORKER_ENVIRON.items()}
    with dask.config.set(env):
        import logging

        # silence_logs: the workers' logs never add lines to a run: their warnings (a task cancelled by
        # Ctrl-C, ...) and their errors, such as "Failed to communicate with scheduler during heartbeat" with a
        # traceback when an interrupt reaches the scheduler first; a task's own error reaches the client as an
        # exception, reported in one line
        return LocalCluster(n_workers=workers, threads_per_worker=threads_per_worker, processes=True,
                            dashboard_address=None, silence_logs=logging.CRITICAL)
