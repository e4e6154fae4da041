"""Fault injection on writes (issue 21.5): Zarr stores, figures, stale temporary files, modes, odd targets.

In-process where a failure can be injected (a serialiser that dies half-way),
a real process only for ``ulimit -f``.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import threading

import numpy as np
import pytest
import xarray as xr

import harmonic
from harmonic import io
from harmonic.errors import HarmonicError
from harmonic.io import atomic, writer

pytest.importorskip("zarr")


@pytest.fixture(scope="module")
def two():
    """Two different sweeps (A, B) of the same shape."""
    return harmonic.sweep("all", [16.0, 90.0]), harmonic.sweep("all", [16.0, 90.0], force=100.0)


def _half_then(exc):
    real = writer._serialise

    def serialise(ds, suffix, tmp, bar=None, checkpoint=None):
        encoded = io.encode(ds)
        encoded[["total"]].to_zarr(tmp, mode="w", zarr_format=2)      # part of the arrays, then the failure
        raise exc

    return real, serialise


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), OSError(27, "File too large")])
def test_an_interrupted_or_failed_zarr_write_keeps_the_previous_store_whole(monkeypatch, tmp_path, two, exc):
    a, b = two
    target = tmp_path / "s.zarr"
    io.write(a, target)
    _, serialise = _half_then(exc)
    monkeypatch.setattr(writer, "_serialise", serialise)
    monkeypatch.setattr(atomic, "_run_writer", lambda ds, suffix, tmp, bar: serialise(ds, suffix, tmp))
    with pytest.raises((KeyboardInterrupt, HarmonicError)):
        io.write(b, target)
    xr.testing.assert_identical(io.read(target), a)
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith((".tmp", ".lnk"))] == []


def test_read_refuses_an_incomplete_store(tmp_path, two):
    a, _ = two
    io.encode(a)[["total"]].to_zarr(tmp_path / "part.zarr", mode="w", zarr_format=2)
    with pytest.raises(HarmonicError, match="incomplete Zarr store"):
        io.read(tmp_path / "part.zarr")


def test_concurrent_writers_leave_one_whole_store(tmp_path, two):
    target = tmp_path / "s.zarr"
    errors = []

    def run(ds):
        try:
            io.write(ds, target)
        except Exception as e:          # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=run, args=(two[i % 2],)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    got = io.read(target)
    assert any(got.identical(ds) for ds in two)
    io.write(two[0], target)                         # the next write removes what concurrent ones left
    versions = [p for p in tmp_path.iterdir() if p.name.endswith(".v")]
    assert 1 <= len(versions) <= 2, versions       # the current one and the newest other complete one


def test_cleanup_never_removes_the_version_the_store_links_to_now(tmp_path, two, monkeypatch):
    """The race the 8 concurrent writers hit under load: a cleanup that read the link before another writer
    published (and finished) removed the version now linked, leaving the store dangling ("not found")."""
    from harmonic.io import atomic

    target = tmp_path / "s.zarr"
    io.write(two[0], target)
    first = os.path.basename(os.readlink(target))
    io.write(two[1], target)
    now = os.path.basename(os.readlink(target))
    monkeypatch.setattr(atomic, "_versions_in_use", lambda *a: {first})      # the link as read before the publish
    atomic.remove_stale(target)
    assert (tmp_path / now).is_dir() and io.read(target).identical(two[1])


def test_readers_never_see_a_mix_during_replaces(tmp_path, two):
    target = tmp_path / "s.zarr"
    io.write(two[0], target)
    stop = threading.Event()
    bad = []

    def read():
        while not stop.is_set():
            got = io.read(target)
            if not any(got.identical(ds) for ds in two):
                bad.append(got)

    reader = threading.Thread(target=read)
    reader.start()
    try:
        for i in range(12):
            io.write(two[i % 2], target)
    finally:
        stop.set()
        reader.join()
    assert bad == []


def test_a_rewritten_store_keeps_its_mode(tmp_path, two):
    target = tmp_path / "s.zarr"
    io.write(two[0], target)
    os.chmod(os.path.realpath(target), 0o700)
    io.write(two[1], target)
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o700


@pytest.mark.parametrize("make", ["file", "symlink-to-file"])
def test_a_zarr_target_that_is_a_file_is_named_not_a_temp_file(tmp_path, two, make):
    target = tmp_path / "s.zarr"
    if make == "file":
        target.write_text("x")
    else:
        (tmp_path / "f").write_text("x")
        target.symlink_to(tmp_path / "f")
    with pytest.raises(HarmonicError) as info:
        io.write(two[0], target)
    assert "is not a Zarr store" in str(info.value) and ".tmp" not in str(info.value) and ".v'" not in str(info.value)


def test_a_link_to_a_device_is_refused_not_replaced(tmp_path, two):
    target = tmp_path / "x.nc"
    target.symlink_to("/dev/null")
    with pytest.raises(HarmonicError, match="not a regular file"):
        io.write(two[0], target)
    assert target.is_symlink() and os.readlink(target) == "/dev/null"


def test_a_successful_zarr_write_prints_nothing(tmp_path, two, capfd):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        io.write(two[0], tmp_path / "s.zarr")
    assert capfd.readouterr().err == ""


def test_a_store_under_ulimit_f_is_one_line_and_the_previous_stays(tmp_path, two):
    target = tmp_path / "s.zarr"
    io.write(two[0], target)
    code = ("import resource, sys, numpy as np, harmonic\n"
            "resource.setrlimit(resource.RLIMIT_FSIZE, (2000, resource.RLIM_INFINITY))\n"
            "from harmonic.cli import main\n"
            "sys.exit(main(['study', '--variants', 'all', '--frequencies', '16', '30', '60', '90', '--vary', "
            "'tool_mass=1:12:40', '--quiet', '--out', sys.argv[1]]))\n")
    proc = subprocess.run([sys.executable, "-c", code, str(target)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "harmonic: error:" in proc.stderr
    xr.testing.assert_identical(io.read(target), two[0])


# -- stale temporary files of other hosts and containers stay (21.5) ----------------------------------------

def test_stale_cleanup_judges_only_its_own_host_by_pid(tmp_path):
    ours = tmp_path / f".out.nc.999999999.{atomic.host_tag()}-ab12.tmp"
    other_host = tmp_path / ".out.nc.999999999.0badc0de-ab12.tmp"       # another host/boot/PID namespace
    untagged = tmp_path / ".out.nc.999999999.ab12.tmp"                  # an older writer's name
    for p in (ours, other_host, untagged):
        p.write_text("x")
    assert io.remove_stale(tmp_path / "out.nc") == [ours]
    old = 2 * atomic.STALE_AGE
    for p in (other_host, untagged):
        os.utime(p, (p.stat().st_atime - old, p.stat().st_mtime - old))
    assert sorted(io.remove_stale(tmp_path / "out.nc")) == sorted([other_host, untagged])


def test_the_host_tag_changes_with_the_pid_namespace(monkeypatch):
    tag = atomic.host_tag()
    real = os.stat

    def fake(path, *a, **k):
        st = real(path, *a, **k)
        if str(path) == "/proc/self/ns/pid":
            return os.stat_result((st.st_mode, st.st_ino + 1, *tuple(st)[2:]))
        return st

    monkeypatch.setattr(atomic, "_TAG", [])
    monkeypatch.setattr(os, "stat", fake)
    if os.path.exists("/proc/self/ns/pid"):
        assert atomic.host_tag() != tag


# -- figures go through the same atomic publish (21.5) ------------------------------------------------------

@pytest.mark.parametrize("exc", [KeyboardInterrupt, OSError])
def test_an_interrupted_or_failed_plot_keeps_the_previous_figures(monkeypatch, tmp_path, exc):
    pytest.importorskip("matplotlib")
    from harmonic.plot import sweep as plot_sweep

    ds = harmonic.sweep("iso10068-z", np.geomspace(1, 1000, 20))
    out = tmp_path / "figs"
    out.mkdir()
    first = plot_sweep.figures_of_sweep(ds, out)
    before = {p.name: p.read_bytes() for p in first}
    calls = []
    real = plot_sweep._grid

    def failing(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:               # the loss figure: total and inertia are saved, then the failure
            raise exc("injected")
        return real(*args, **kwargs)

    monkeypatch.setattr(plot_sweep, "_grid", failing)
    with pytest.raises(exc):
        plot_sweep.figures_of_sweep(harmonic.sweep("iso10068-z", np.geomspace(1, 1000, 20), force=50.0), out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before      # the old figures, whole; no temp file


def test_write_figures_publishes_only_complete_sets(tmp_path):
    pytest.importorskip("matplotlib")
    from harmonic.plot.common import write_figures

    (tmp_path / "a.png").write_bytes(b"old")

    def boom(ax):
        raise RuntimeError("injected")

    with pytest.raises(RuntimeError):
        write_figures(tmp_path, [("a.png", [lambda ax: ax.plot([0, 1])]), ("b.png", [boom])])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png"] and (tmp_path / "a.png").read_bytes() == b"old"


def test_a_zarr_store_is_sized_against_ulimit_f_per_file(tmp_path, two):
    """``ulimit -f`` limits each file: a store whose total is over it but whose largest array is not is written."""
    from harmonic.io.target import estimate_bytes, largest_file_bytes

    ds = harmonic.sweep("all", np.geomspace(1, 1000, 2000))
    total, largest = estimate_bytes(ds, ".zarr"), largest_file_bytes(ds, ".zarr")
    assert largest < total
    limit = (largest + total) // 2 + 4096
    code = ("import resource, sys, harmonic\n"
            f"resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, resource.RLIM_INFINITY))\n"
            "from harmonic import io\n"
            "import numpy as np\n"
            "io.write(harmonic.sweep('all', np.geomspace(1, 1000, 2000)), sys.argv[1])\n")
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "s.zarr")], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    xr.testing.assert_identical(io.read(tmp_path / "s.zarr"), ds)


def test_an_interrupted_study_on_local_workers_prints_one_line(tmp_path):
    """SIGINT reaches the workers too (one process group): their logs and the cluster's teardown stay silent."""
    import signal
    import time

    pytest.importorskip("distributed")
    proc = subprocess.Popen([sys.executable, "-m", "harmonic", "study", "--workers", "2", "--frequencies", "16", "30",
                             "--monte-carlo", "20000", "--window", "30", "--quiet", "--out", str(tmp_path / "w.nc")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(10)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["harmonic: interrupted (SIGINT)"], err
    assert not (tmp_path / "w.nc").exists()


@pytest.mark.parametrize("delay", [1.0, 3.0])
def test_a_study_interrupted_while_its_workers_start_prints_one_line(tmp_path, delay):
    """SIGINT while the local cluster is still starting (under load, the first seconds): one line, exit 130, no hang.

    The workers' heartbeat errors ("Failed to communicate with scheduler", with a traceback) were logged at ERROR
    and printed; and an interrupt during the cluster's start bypassed the muting of its teardown.
    """
    import signal
    import time

    pytest.importorskip("distributed")
    proc = subprocess.Popen([sys.executable, "-m", "harmonic", "study", "--workers", "2", "--frequencies", "16", "30",
                             "--monte-carlo", "20000", "--window", "30", "--quiet", "--out", str(tmp_path / "w.nc")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=90)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("the interrupted study did not exit within 90 s")
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["harmonic: interrupted (SIGINT)"], err
    assert not (tmp_path / "w.nc").exists()


def test_the_responses_csv_writer_checks_for_signals_between_pieces(monkeypatch, tmp_path):
    """A pending SIGINT is delivered between pieces (a variant, or about 10^6 rows), not after the whole file."""
    from harmonic.io import csv as tidy

    ds = harmonic.responses("all", np.geomspace(10, 500, 40))
    checks = []

    def checkpoint():
        checks.append(1)
        if len(checks) == 2:
            raise KeyboardInterrupt

    with open(tmp_path / "x.csv", "wb") as handle, pytest.raises(KeyboardInterrupt):
        tidy._write_csv(ds, handle, checkpoint=checkpoint)
    assert len(checks) == 2
