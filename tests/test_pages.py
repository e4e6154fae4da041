"""harmonic.pages: faulting result memory in before the kernel writes it."""

import importlib
import resource

import numpy as np
import pytest

from harmonic import pages

sweep_module = importlib.import_module("harmonic.sweep")
PAGE = pages.PAGE


def test_prefault_leaves_the_values_alone():
    a = np.arange(3 * 2**20, dtype=float)             # 24 MB, written: every page mapped already
    b = np.empty((4, 2**20))                           # fresh
    b[1] = 7.0
    before = b[1].copy()
    pages.prefault([a, b])
    assert np.array_equal(a, np.arange(3 * 2**20, dtype=float))
    assert np.array_equal(b[1], before)


@pytest.mark.skipif(not pages.supported(), reason="no MADV_POPULATE_WRITE here")
def test_prefaulted_pages_do_not_fault_when_written():
    a = np.empty(2**23)                                # 64 MB, fresh
    n = pages.prefault([a])
    assert n >= a.nbytes - 2 * PAGE
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    a.fill(1.0)
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0
    assert faults < 0.01 * a.nbytes / PAGE             # without prefault: one per page (or per 2 MB huge page)


def test_only_whole_pages_inside_big_contiguous_arrays():
    big = np.empty(2**20)
    ranges = pages._ranges([big, np.empty(10), big[::2], np.empty((2**19, 2))[:, 0]], pages.MIN_BYTES)
    assert len(ranges) == 1                            # small and strided arrays are skipped
    start, stop = ranges[0]
    assert start % PAGE == 0 and stop % PAGE == 0
    assert big.ctypes.data <= start < stop <= big.ctypes.data + big.nbytes
    assert stop - start >= big.nbytes - 2 * PAGE
    read_only = np.empty(2**20)
    read_only.flags.writeable = False
    assert pages._ranges([read_only], 0) == []
    assert pages.prefault([np.empty(16)]) == 0


def test_sweep_is_the_same_with_and_without_prefault(monkeypatch):
    f = np.linspace(0.5, 900.0, 60_000)                # compiled-kernel size, prefaulted
    with_prefault = sweep_module.sweep("all", f)
    calls = []
    monkeypatch.setattr(sweep_module, "prefault", lambda arrays, **kw: calls.append(len(arrays)) or 0)
    without = sweep_module.sweep("all", f)
    assert with_prefault.identical(without)
    if sweep_module.use_compiled(f.size):
        assert calls == [6]                            # the five result blocks and the total
