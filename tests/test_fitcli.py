"""``harmonic fit``: output, files written atomically, one-line errors with exit 2, interruption."""

from __future__ import annotations

import numpy as np
import pytest

import harmonic
from harmonic.fitkernel import model_curve
from harmonic.quantities import THIRD_OCTAVES

F = np.array(THIRD_OCTAVES)


def run(argv):
    from harmonic.cli import main

    return main(["fit", *argv])


@pytest.fixture
def cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    z = model_curve(harmonic.load("iso10068-z", tool_mass=0.0), "impedance", F)
    lines = "".join(f"{f},{abs(v)},{np.degrees(np.angle(v))}\n" for f, v in zip(F.tolist(), z.tolist()))
    (tmp_path / "z.csv").write_text("frequency [Hz],modulus [N s/m],phase [deg]\n" + lines)
    return tmp_path


def test_fit_writes_the_model_and_the_figure(cwd, capsys):
    status = run(["z.csv", "--model", "iso10068-z", "--free", "z1-z2.k,z2-z3.k,z2-z3.c", "--out", "fitted.toml",
                  "--plot", "fit.png"])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "z2-z3.c" in out and "RMS error" in out and "wrote fitted.toml" in out
    fitted = harmonic.load(cwd / "fitted.toml", tool_mass=0.0)
    for name, value in harmonic.load("iso10068-z", tool_mass=0.0).parameters().items():
        assert fitted.parameters()[name] == pytest.approx(value, rel=1e-8)
    assert (cwd / "fit.png").stat().st_size > 1000
    assert sorted(p.name for p in cwd.iterdir()) == ["fit.png", "fitted.toml", "z.csv"]


ERRORS = [
    (["z.csv", "--model", "iso10068-z", "--free", "z9.mass"], "free: unknown parameter 'z9.mass'"),
    (["z.csv", "--model", "iso10068-z", "--free", ","], "free: no parameter to fit"),
    (["z.csv", "--model", "nope", "--free", "z1.mass"], "unknown variant 'nope'"),
    (["missing.csv", "--model", "iso10068-z", "--free", "z1.mass"], "data file 'missing.csv' not found"),
    (["bad.csv", "--model", "iso10068-z", "--free", "z1.mass"], "frequency 10.0 Hz is given twice"),
    (["z.csv", "z.csv", "--model", "iso10068-z", "--free", "z1.mass", "--quantity", "a,b,c"],
     "--quantity: 3 quantities for 2 DATA files"),
    (["z.csv", "--model", "iso10068-z", "--free", "z1.mass", "--out", "fitted.txt"], "must end in .toml"),
    (["z.csv", "--model", "iso10068-z", "--free", "z1.mass", "--out", "no/dir/f.toml"], "does not exist"),
    (["z.csv", "--model", "iso10068-z", "--free", "z1.mass", "--starts", "many"], "--starts must be a whole number"),
    (["z.csv", "--model", "iso10068-z", "--free", "z1.mass", "--quantity", "transmissibility"], "name the point"),
    (["z.csv", "--model", "iso10068-z", "--free", "z1.mass", "--tool-mass", "-1"], "--tool-mass"),
]


@pytest.mark.parametrize("argv, message", ERRORS, ids=[m for _, m in ERRORS])
def test_mistakes_are_one_line_exit_2_and_write_nothing(cwd, capsys, argv, message):
    (cwd / "bad.csv").write_text("frequency,modulus,phase\n10,1,2\n10,1,3\n")
    before = sorted(p.name for p in cwd.iterdir())
    assert run([*argv, "--plot", "fit.png"] if "--out" not in argv else argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("harmonic: error: ") and message in err, err
    assert sorted(p.name for p in cwd.iterdir()) == before


def test_warnings_go_to_stderr(cwd, capsys):
    assert run(["z.csv", "--model", "iso10068-z", "--free", "all", "--starts", "1"]) == 0
    err = capsys.readouterr().err
    assert "harmonic: warning: z1.mass and z2-z3.k are not separately identifiable" in err, err


def test_interrupted_fit_keeps_the_previous_file(cwd, capsys, monkeypatch):
    (cwd / "fitted.toml").write_text("old")
    import importlib

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(importlib.import_module("harmonic.fit"), "fit", interrupted)
    assert run(["z.csv", "--model", "iso10068-z", "--free", "z1.mass", "--out", "fitted.toml"]) == 130
    assert (cwd / "fitted.toml").read_text() == "old"
    assert "interrupted" in capsys.readouterr().err
