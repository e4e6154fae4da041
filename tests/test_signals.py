"""Signals during a file write (issue 14, items 1-2).

Rules: after SIGINT the exit status is 130 (SIGTERM: 143), stderr is one line, the
previous file is untouched and no temporary file is left; a run whose write
completed before the signal exits 0 with the new file. Never both. After SIGKILL
the leftover temporary file is removed by the next write to the same place.
"""

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import harmonic
from harmonic import io

ROOT = Path(__file__).resolve().parents[1]
POINTS = 30_000                # ~34 MB of NetCDF: a write of a few tenths of a second
pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="POSIX signals")


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT), "HARMONIC_ENGINE": "numpy"}


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _start(cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "harmonic", "sweep", "--points", str(POINTS), "--out", "big.nc"],
                            cwd=cwd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _await_write(proc: subprocess.Popen) -> None:
    """Block until the command has printed its summary: it writes the file right after."""
    for line in proc.stdout:
        if line.startswith("dong2007-v4"):
            return
    raise AssertionError("the sweep ended before its summary")


@pytest.fixture(scope="module")
def previous(tmp_path_factory):
    path = tmp_path_factory.mktemp("prev") / "big.nc"
    io.write(harmonic.sweep("iso10068-z", [16.0]), path)
    return path


#: Runs ``harmonic sweep`` once per trial in a forked copy of one interpreter (the imports paid once), signals
#: it a given time after its summary (the file write starts there) and prints the exit status and stderr.
DRIVER = r"""
import json, os, signal, sys, time
import harmonic.cli
plan = json.loads(sys.argv[1])
for sig, delay, cwd, name in plan:
    out_r, out_w = os.pipe(); err_r, err_w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.chdir(cwd); os.dup2(out_w, 1); os.dup2(err_w, 2)
        sys.argv = ["harmonic", "sweep", "--points", str(%(points)d), "--out", name]
        code = 1
        try:
            code = harmonic.cli.main()
        finally:
            sys.stdout.flush(); sys.stderr.flush(); os._exit(code)
    os.close(out_w); os.close(err_w)
    out = os.fdopen(out_r); seen = []
    for line in out:
        seen.append(line)
        if line.startswith("dong2007-v4"):
            break
    time.sleep(delay)
    os.kill(pid, sig)
    rest = out.read(); err = os.fdopen(err_r).read()
    status = os.waitpid(pid, 0)[1]
    print(json.dumps([sig, delay, cwd, name, os.waitstatus_to_exitcode(status), "".join(seen) + rest, err]), flush=True)
""" % {"points": POINTS}


@pytest.mark.parametrize("name", ["big.nc", "big.csv"])
def test_interrupts_at_many_moments_of_the_write(tmp_path, previous, name):
    # moments after the summary (the write starts there): before, inside and after the write (NetCDF in a
    # forked writer, CSV in this process)
    plan = [(int(signal.SIGINT), d) for d in (0.0, 0.04, 0.12, 0.3, 0.6, 1.2)] + [(int(signal.SIGTERM), 0.08)]
    if name.endswith(".csv"):     # written in this process among BLAS and polars threads: more moments
        plan += [(int(signal.SIGINT), d) for d in (0.02, 0.08, 0.2)] + [(int(signal.SIGTERM), d) for d in (0.2, 0.4)]
    trials = []
    for i, (sig, delay) in enumerate(plan):
        cwd = tmp_path / f"run{i}"
        cwd.mkdir()
        (cwd / name).write_bytes(previous.read_bytes())
        trials.append((sig, delay, str(cwd), name))
    import json

    run = subprocess.run([sys.executable, "-c", DRIVER, json.dumps(trials)], env=_env(), capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    outcomes = []
    for line in run.stdout.splitlines():
        sig, delay, cwd, name, code, out, err = json.loads(line)
        cwd = Path(cwd)
        leftovers = [p.name for p in cwd.iterdir() if p.name != name]
        assert leftovers == [], (sig, delay, leftovers)
        assert "Exception ignored" not in err and "Traceback" not in err, err
        if code == 0:                                 # the write completed before the signal
            assert err == "" and out.splitlines()[-1].startswith(f"wrote {name}"), (out, err)
            if name.endswith(".nc"):
                back = io.read(cwd / name)
                assert back.sizes["frequency"] == POINTS
                np.testing.assert_allclose(back.frequency.values[[0, -1]], [1.0, 1000.0])
            else:                                     # every row there: 19 points of the 5 models x 3 kinds
                lines = (cwd / name).read_text().splitlines()
                assert len(lines) == 1 + POINTS * 19 * 3 and lines[-1].startswith("dong2007-v4,1000.0,4,")
        else:
            assert code == 128 + sig, (sig, delay, code, err)
            assert err == f"harmonic: interrupted ({signal.Signals(sig).name})\n"
            assert not out.splitlines()[-1].startswith("wrote"), out
            assert _digest(cwd / name) == _digest(previous), (sig, delay)
        outcomes.append(code)
    assert len(outcomes) == len(plan)
    assert 130 in outcomes and 143 in outcomes, outcomes     # the plan does interrupt writes in progress


def test_sigkill_leftover_is_removed_by_the_next_write(tmp_path, previous):
    (tmp_path / "big.nc").write_bytes(previous.read_bytes())
    proc = _start(tmp_path)
    _await_write(proc)
    deadline = time.monotonic() + 20
    while not any(p.name.endswith(".tmp") for p in tmp_path.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.kill()
    proc.communicate()
    time.sleep(0.2)                                    # the writer dies with its parent (PR_SET_PDEATHSIG)
    stale = [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert stale and all(p.startswith(f".big.nc.{proc.pid}.") for p in stale), stale
    assert _digest(tmp_path / "big.nc") == _digest(previous)
    io.write(harmonic.sweep("iso10068-z", [30.0]), tmp_path / "big.nc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.nc"]


def test_stale_files_of_live_processes_and_other_names_stay(tmp_path):
    mine = tmp_path / f".out.nc.{os.getpid()}.ab.tmp"             # a write in progress in this process
    other = tmp_path / ".other.nc.999999999.ab.tmp"               # another target
    odd = tmp_path / ".out.nc.XYZ.tmp"                            # not our pattern
    for p in (mine, other, odd):
        p.write_text("x")
    assert io.remove_stale(tmp_path / "out.nc") == []
    assert all(p.exists() for p in (mine, other, odd))


@pytest.mark.parametrize("name", ["big.nc", "big.csv"])
def test_library_sigterm_cleans_up_then_terminates(tmp_path, previous, name):
    """A library caller (default SIGTERM): the temporary file goes, the old file stays, the process dies of it."""
    target = tmp_path / name
    target.write_bytes(previous.read_bytes())
    code = ("import sys, numpy as np, harmonic; from harmonic import io\n"
            f"ds = harmonic.sweep('all', np.geomspace(1, 1000, {POINTS}))\n"
            "print('ready', flush=True)\n"
            "io.write(ds, sys.argv[1])\n")
    proc = subprocess.Popen([sys.executable, "-c", code, str(target)], env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    deadline = time.monotonic() + 20
    while not any(p.name.endswith(".tmp") for p in tmp_path.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGTERM
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]
    assert _digest(target) == _digest(previous)
