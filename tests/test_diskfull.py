"""A full disk and a file-size limit (issue 14, item 3).

Rule: one line naming the cause ("no space left on device", "file size limit
exceeded"), exit status 2, no crash (before: a segfault of the HDF5 library when it
closed the file after the failed write, also in a library caller), the previous
file intact, no temporary file left.
"""

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

import harmonic
from harmonic import HarmonicError, io

ROOT = Path(__file__).resolve().parents[1]
resource = pytest.importorskip("resource")


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT), "HARMONIC_ENGINE": "numpy"}


def _limited(code: str, cwd: Path, limit: int = 2_000_000) -> subprocess.CompletedProcess:
    """Run ``code`` in Python under ``ulimit -f`` = ``limit`` bytes."""
    pre = f"import resource; resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, resource.RLIM_INFINITY))\n"
    return subprocess.run([sys.executable, "-c", pre + code], cwd=cwd, env=_env(), capture_output=True, text=True,
                          timeout=120)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture()
def previous(tmp_path):
    for name in ("f.nc", "f.csv"):
        io.write(harmonic.sweep("iso10068-z", [16.0]), tmp_path / name)
    return {name: _digest(tmp_path / name) for name in ("f.nc", "f.csv")}


def test_cli_over_the_file_size_limit(tmp_path, previous):
    run = _limited("import sys, harmonic.cli; sys.argv = ['harmonic', 'sweep', '--points', '4000', '--out', "
                   "'f.nc']; sys.exit(harmonic.cli.main())", tmp_path)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and run.stderr.startswith("harmonic: error: out: cannot write 'f.nc': "
                                                                 "file size limit exceeded"), run.stderr
    assert _digest(tmp_path / "f.nc") == previous["f.nc"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.csv", "f.nc"]


@pytest.mark.parametrize("name", ["f.nc", "f.csv"])
def test_library_caller_survives_a_write_failing_midway(tmp_path, previous, name):
    """The size estimate is defeated, so the writer really hits EFBIG in the middle of the file."""
    code = ("import gc, numpy as np, harmonic; from harmonic import io\n"
            "io.atomic.estimate_bytes = lambda ds, suffix='.nc': 0\n"
            "ds = harmonic.sweep('all', np.geomspace(1, 1000, 4000))\n"
            "try:\n"
            f"    io.write(ds, {name!r})\n"
            "except harmonic.HarmonicError as e:\n"
            "    print(e)\n"
            "gc.collect()\n"
            "print('alive')\n")
    run = _limited(code, tmp_path)
    assert run.returncode == 0, (run.returncode, run.stderr)          # not -11 (segfault)
    assert run.stdout.splitlines() == [f"out: cannot write {name!r}: file size limit exceeded", "alive"], run.stdout
    assert _digest(tmp_path / name) == previous[name]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.csv", "f.nc"]


def test_no_space_left_is_refused_before_writing(tmp_path, monkeypatch, previous):
    monkeypatch.setattr(io.target, "_free_space", lambda directory: (1000.0, float("inf")))
    with pytest.raises(HarmonicError) as exc:
        io.write(harmonic.sweep("all", [16.0, 30.0]), tmp_path / "f.nc")
    message = str(exc.value)
    assert "\n" not in message and "no space left on device" in message and "free" in message
    assert _digest(tmp_path / "f.nc") == previous["f.nc"]


def test_enospc_from_the_writer_is_named(tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io.writer, "encode", full)
    with pytest.raises(HarmonicError, match="no space left on device$"):
        io.write(harmonic.sweep("iso10068-z", [16.0]), tmp_path / "g.nc")
    assert list(tmp_path.iterdir()) == []
