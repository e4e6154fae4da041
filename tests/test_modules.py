"""Module and function names do not shadow each other: ``harmonic.sweep`` is the module, callable as the function.

The seven modules named after the function they define (sweep, compare, study,
montecarlo, sensitivity, responses, respond) are callable modules: ``import
harmonic.sweep as m`` gives the module, ``harmonic.sweep(...)`` and ``from
harmonic import sweep; sweep(...)`` call the function, ``help()`` shows the
module's documentation with the function's, :func:`inspect.signature` the
function's signature. ``dir(harmonic)`` lists the public API only.
"""

from __future__ import annotations

import inspect
import pickle
import pydoc
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import harmonic

ROOT = Path(__file__).resolve().parents[1]
CALLABLE = ("sweep", "compare", "study", "montecarlo", "sensitivity", "responses", "respond")


def test_in_a_fresh_interpreter_import_as_gives_the_module_and_from_import_the_same():
    code = ("import sys, types\n"
            f"for name in {CALLABLE!r}:\n"
            "    exec(f'import harmonic.{name} as m')\n"
            "    assert isinstance(m, types.ModuleType) and m.__name__ == 'harmonic.' + name, (name, m)\n"
            "    assert m is sys.modules['harmonic.' + name] and callable(m), name\n"
            "    exec(f'from harmonic import {name} as f')\n"
            "    import harmonic\n"
            "    assert f is m and getattr(harmonic, name) is m, name\n"
            "print('ok')")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def test_first_access_through_the_package_gives_the_callable_module():
    code = ("import harmonic, sys\n"
            "m = harmonic.study\n"
            "assert m is sys.modules['harmonic.study'] and callable(m) and callable(m.study)\n"
            "print('ok')")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


@pytest.mark.parametrize("name", CALLABLE)
def test_the_module_is_callable_with_the_functions_signature_and_documentation(name):
    module = sys.modules.get(f"harmonic.{name}") or getattr(harmonic, name)
    function = getattr(module, name)
    assert isinstance(module, types.ModuleType) and isinstance(function, types.FunctionType)
    assert inspect.signature(module) == inspect.signature(function)
    text = pydoc.render_doc(module, renderer=pydoc.plaintext)
    assert module.__doc__.strip().splitlines()[0] in text                 # the module's documentation
    assert function.__doc__.strip().splitlines()[0] in text               # and the function's
    assert pickle.loads(pickle.dumps(module)) is module                   # by name, e.g. to dask workers


def test_calling_the_module_is_calling_the_function():
    from harmonic import compare, responses, sweep

    f = [16.0, 90.0]
    xr.testing.assert_identical(sweep("all", f, window=300.0), sweep.sweep("all", f, window=300.0))
    xr.testing.assert_identical(compare(sweep("all", f)), compare.compare(sweep.sweep("all", f)))
    a, b = responses("iso10068-z", f), responses.responses("iso10068-z", f)
    assert np.array_equal(a.impedance.values, b.impedance.values)


def test_dir_lists_the_public_api_and_public_subpackages_only():
    names = set(dir(harmonic))
    assert {"io", "plot", "engine", "sweep", "respond", "Sine", "HarmonicError", "__version__"} <= names
    assert set(harmonic.__all__) <= names
    internal = {"cli", "reports", "parallel", "modelfile", "limits", "models", "_xarray", "studycli",
                "respondplot", "impedancecli", "studyreport"}
    assert not names & internal, sorted(names & internal)
    assert isinstance(harmonic.cli, types.ModuleType)          # still reachable by its name
