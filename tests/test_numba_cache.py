"""The compiled kernel's on-disk cache: a fresh process loads it instead of compiling, also from a read-only install.

numba keeps the machine code next to ``harmonic/engine/compiled.py`` (``__pycache__``)
or, where that directory is not writable (a system-wide or read-only install), in the
user's cache directory (``$XDG_CACHE_HOME/numba``, else ``~/.cache/numba``). These
tests run fresh interpreters: the first may compile (a few seconds, once), the second
must find the code in the cache (numba's own hit and miss counters, no timing).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from harmonic.engine import compiled

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba is not importable")

ROOT = Path(__file__).resolve().parents[1]

_PROBE = """
import json
import numpy as np
from harmonic.engine import compiled
from harmonic.engine.steady import steady_batch
compiled.warm()
k = compiled._kernel()
m, C, K = np.array([[2.0, 1.0]]), np.array([[[4.0, -1.0], [-1.0, 2.0]]]), np.array([[[800.0, -300.0], [-300.0, 500.0]]])
w, f = np.linspace(1.0, 100.0, 600), np.array([[0.0, 1.0]])
a = steady_batch(m, C, K, w, f, engine="compiled")[0]
b = steady_batch(m, C, K, w, f, engine="lapack")[0]
print(json.dumps({"hits": k.stats.cache_hits.total(), "misses": k.stats.cache_misses.total(),
                  "path": str(k.stats.cache_path), "file": compiled.__file__,
                  "err": float(np.max(np.abs(a - b) / np.abs(b)))}))
"""


def _fresh(env: dict, *, user: int | None = None, cwd: str | None = None) -> dict:
    cmd = [sys.executable, "-c", _PROBE]
    if user is not None:                      # run as an unprivileged user: the install is not writable
        cmd = ["setpriv", f"--reuid={user}", f"--regid={user}", "--clear-groups", *cmd]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_a_fresh_process_loads_the_kernel_from_the_cache():
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    _fresh(env)                                                   # fills the cache if it is empty or stale
    got = _fresh(env)
    assert got["hits"] >= 1 and got["misses"] == 0, got
    assert got["err"] < 1e-12


def test_a_read_only_install_caches_in_the_user_cache_directory():
    """The package where the process cannot write: the code goes to (and comes back from) the user's cache."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")}
    base = Path(tempfile.mkdtemp(prefix="harmonic-ro-"))
    try:
        cache = base / "cache"
        cache.mkdir()
        env |= {"XDG_CACHE_HOME": str(cache), "HOME": str(base)}
        user = None
        if os.geteuid() == 0:                 # root writes anywhere: run as nobody, the install is root's
            if shutil.which("setpriv") is None:
                pytest.skip("running as root without setpriv")
            user = 65534
            os.chown(base, user, user)
            os.chown(cache, user, user)
            cwd = str(base)
        else:                                 # a copy of the package made read-only
            site = base / "site"
            shutil.copytree(ROOT / "harmonic", site / "harmonic",
                            ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
            for path in sorted(site.rglob("*"), reverse=True) + [site]:
                path.chmod(0o555 if path.is_dir() else 0o444)
            env["PYTHONPATH"] = str(site)
            cwd = str(base)
        first = _fresh(env, user=user, cwd=cwd)
        second = _fresh(env, user=user, cwd=cwd)
        assert Path(second["path"]).is_relative_to(cache), second          # not next to the sources
        assert second["hits"] >= 1 and second["misses"] == 0, (first, second)
        assert first["err"] < 1e-12 and second["err"] < 1e-12
    finally:
        for path in base.rglob("*"):
            if not path.is_symlink():
                path.chmod(0o755 if path.is_dir() else 0o644)
        shutil.rmtree(base, ignore_errors=True)


def test_one_argument_type_whatever_the_model_size():
    """A one-point model passes the same numba types as a four-point one (one cached signature, not two)."""
    import numba
    from harmonic.engine.elimination import make_plan

    def types(n):
        F = 8
        out = {k: np.empty((n, F), dtype=complex if k == "displacement" else float).T
               for k in ("displacement", "inertia", "loss", "elasticity", "share")} | {"total": np.empty(F)}
        pat = np.eye(n, dtype=bool) | np.eye(n, k=1, dtype=bool) | np.eye(n, k=-1, dtype=bool)
        K = 2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
        job = compiled.prepare(make_plan(pat, [False] * (n - 1) + [True]), np.ones(n), 0.1 * K, K, np.ones(F),
                               1.0, n - 1, out, growth=16.0)
        return [numba.typeof(a) for a in job.args]

    assert types(1) == types(4)
