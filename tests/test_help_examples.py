"""Every example command line of every ``--help`` and of the README runs as written (issue 20, item 5).

The examples are collected from the help text itself (the ``examples:`` section of
``harmonic --help`` and of each command's ``--help``) and from the README's console
blocks (lines ``$ harmonic ...``). Each runs in process (:func:`harmonic.cli.main`)
in its own temporary directory holding the input files it names, made by
:func:`_inputs` (a small sweep, responses, respond and study file, a model file, a
band table, an excitation file, recordings, fit data); an absolute ``/tmp/...``
output is moved into that directory. Each must exit 0 and leave its output file
(``--out``, ``--plot`` or the command's default); a README line that is followed by
its ``harmonic: error:`` output must exit 2 instead. The few examples that run for
minutes by design are in :data:`HEAVY` with the reason.
"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

import harmonic
from harmonic.cli import COMMANDS, DELEGATES, main

ROOT = Path(__file__).resolve().parents[1]

#: Examples that run for minutes by design (prefix of the command line -> why it is not run here).
HEAVY = {
    "harmonic validate": "time stepping for minutes (the paper's cases over 300 s); validate's paths are run by "
                         "tests/test_validation.py and its --quick choice by tests/test_defects_cli.py",
    "python -m validation": "the same as harmonic validate --quick (8 s of time stepping)",
    "harmonic bench": "benchmarks time for minutes by design; tests/test_bench.py runs every section on tiny sizes",
    "python -m validation.benchmark": "the benchmark (minutes); tests/test_bench.py runs it on tiny sizes",
    "harmonic study --variants dong2007-v2 --points 1000 --fmax 1000 --monte-carlo 100000 --workers 2":
        "1e8 evaluations on a local dask cluster: the scale-out example; tests/test_dask.py runs the cluster small",
}


def _help(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(argv) == 0
    return out.getvalue()


def _examples_of(text: str) -> list[str]:
    """The command lines of the ``examples:`` section of a help text (comments and descriptions cut off)."""
    lines, found, inside = text.splitlines(), [], False
    for i, line in enumerate(lines):
        if line.strip() == "examples:":
            inside = True
            continue
        if inside and line and not line.startswith(" "):
            inside = False
        command = line.strip()
        if inside and (command.startswith("harmonic ") or command.startswith("python -m ")):
            while command.endswith("\\"):                       # a continued line
                i += 1
                command = command[:-1].rstrip() + " " + lines[i].strip()
            found.append(re.split(r"\s{2,}|\s#", command)[0].strip())
    return found


def help_examples() -> list[str]:
    texts = [_help(["--help"])] + [_help([name, "--help"]) for name in (*COMMANDS, *DELEGATES)]
    return list(dict.fromkeys(e for text in texts for e in _examples_of(text)))


def readme_examples(*, all_lines: bool = False) -> list[tuple[str, bool]]:
    """``(command line, expected to fail)`` of each ``$ harmonic ...`` line of the README not also in a help."""
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    out = []
    for i, line in enumerate(lines):
        if line.startswith("$ harmonic "):
            fails = i + 1 < len(lines) and lines[i + 1].startswith("harmonic: error:")
            out.append((re.split(r"\s{2,}|\s#", line[2:])[0].strip(), fails))
    shown = set() if all_lines else set(help_examples())
    return [(line, fails) for line, fails in dict.fromkeys(out) if line not in shown]    # each line runs once


# -- the input files the examples name ------------------------------------------------------------------------

_MODEL = ('name = "my model"\ndrive = "z2"\n[points.z1]\nlabel = "arm"\nmass = 2.0\n'
          '[points.z2]\nlabel = "hand"\nmass = 0.5\n'
          '[[elements]]\nbetween = ["ground", "z1"]\nk = 20000.0\nc = 100.0\n'
          '[[elements]]\nbetween = ["z1", "z2"]\nk = 50000.0\nc = 60.0\n')
_EXCITATIONS = ('[[excitation]]\nkind = "pulses"\npeak = 500\nrate = 30\nwidth = 0.004\n'
                '[[excitation]]\nkind = "sine"\nfrequency = 40\namplitude = 100\n')


def _recording(seconds: float = 1.0):
    from harmonic.synthetic import grinder

    return grinder(seconds=seconds, rate=4096.0)


def _recording_csv(path: Path, rec) -> None:
    t = np.arange(rec.shape[1]) / rec.rate
    rows = np.column_stack([t, rec.samples.T])
    path.write_text("time,x,y,z\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows))


def _fit_data(path: Path, model, quantity: str, point=None) -> None:
    from harmonic.fitkernel import model_curve
    from harmonic.quantities import THIRD_OCTAVES

    f = np.array(THIRD_OCTAVES)
    v = model_curve(model, quantity, f) if point is None else model_curve(model, quantity, f, point=point)
    path.write_text("frequency [Hz],modulus,phase [deg]\n"
                    + "".join(f"{a},{abs(b)},{np.degrees(np.angle(b))}\n" for a, b in zip(f.tolist(), v.tolist())))


def _inputs(tmp: Path, argv: list[str]) -> None:
    """Write into ``tmp`` every input file ``argv`` names (by name and by the option before it)."""
    hand = harmonic.load("iso10068-z", tool_mass=0.0)
    names = [(name, argv[i - 1] if i else "") for i, word in enumerate(argv) for name in re.split(r"[,=]", word)]
    for arg, before in names:                                  # iso10068-z,my-model.toml names a file too
        path = tmp / arg
        if not arg or path.exists() or before in ("--out", "--plot"):
            continue
        if arg == "sweep.nc":
            harmonic.io.write(harmonic.sweep(["iso10068-z", "dong2007-v1"], [16.0, 30.0, 60.0, 90.0]), path)
        elif arg == "responses.nc":
            harmonic.io.write(harmonic.responses("iso10068-z", np.geomspace(10, 500, 20)), path)
        elif arg == "respond.nc":
            from harmonic.excitation import PulseTrain

            harmonic.io.write(harmonic.respond("iso10068-z", PulseTrain(500.0, 30.0, 4e-3)), path)
        elif arg == "study.nc":
            harmonic.io.write(harmonic.study("iso10068-z", [16.0, 30.0], vary={"tool_mass": [2.0, 6.0]}), path)
        elif arg == "my-model.toml":
            path.write_text(_MODEL)
        elif arg == "gloved.toml":
            harmonic.io.save_model(harmonic.with_glove(hand, k=1.5e5, c=60.0, mass=0.02), path)
        elif arg == "fitted.toml":
            harmonic.io.save_model(hand, path)
        elif arg == "tools.toml":
            path.write_text(_EXCITATIONS)
        elif arg == "grinder.csv" and before == "--random":
            path.write_text("f_lo,f_hi,psd\n10,100,2\n100,400,0.5\n")
        elif arg in ("grinder.csv", "hammer.csv"):
            _recording_csv(path, _recording())
        elif arg.endswith(".nc") and arg.startswith(("grinder", "hammer")):
            _recording().to_dataarray().to_netcdf(path)
        elif arg.endswith(".wav"):
            import scipy.io.wavfile

            rec = _recording()
            scipy.io.wavfile.write(path, int(rec.rate), (rec.samples.T / np.abs(rec.samples).max() * 3e4)
                                   .astype(np.int16))
        elif arg == "z.csv":
            _fit_data(path, hand, "impedance")
        elif arg == "tr.csv":
            model = (harmonic.with_glove(hand, k=1.5e5, c=60.0, mass=0.02) if "gloved.toml" in argv
                     else harmonic.load("dong2007-v1", tool_mass=0.0))
            _fit_data(path, model, "transmissibility", point=2 if "gloved.toml" in argv else 1)


#: Output each command writes without ``--out`` (None: it prints only).
DEFAULT_OUT = {"sweep": "sweep.nc", "responses": "responses.nc", "respond": "respond.nc", "study": None,
               "compare": None, "models": None, "impedance": None, "exposure": None, "fit": None,
               "reproduce": "reports", "validate": None}


def _expected_output(argv: list[str]) -> list[str]:
    outs = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a in ("--out", "--plot")]
    if outs:
        return outs
    command = argv[0]
    if command == "plot":
        return [f"{Path(argv[1]).stem}-figures"]
    return [DEFAULT_OUT[command]] if DEFAULT_OUT.get(command) else []


def _run(line: str, tmp: Path, monkeypatch, capsys, *, fails: bool = False) -> None:
    for prefix, reason in HEAVY.items():
        if line == prefix or line.startswith(prefix + " "):
            pytest.skip(reason)
    words = shlex.split(line)
    assert words[0] == "harmonic", line
    argv = [str(tmp / Path(w).relative_to("/tmp")) if w.startswith("/tmp/") else w for w in words[1:]]
    monkeypatch.chdir(tmp)
    _inputs(tmp, argv)
    code = main(argv)
    captured = capsys.readouterr()
    if fails:
        assert code == 2 and captured.err.startswith("harmonic: error:"), (line, captured.err)
        return
    assert code == 0, (line, captured.err[-2000:])
    for out in _expected_output(argv):
        assert (tmp / out).exists(), f"{line}: no {out}"
    if not _expected_output(argv):
        assert captured.out.strip(), f"{line}: printed nothing"


@pytest.mark.parametrize("line", help_examples(), ids=lambda line: line[:70])
def test_every_help_example_runs_as_written(line, tmp_path, monkeypatch, capsys):
    _run(line, tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize("line, fails", readme_examples(), ids=lambda x: str(x)[:70])
def test_every_readme_command_runs_as_written(line, fails, tmp_path, monkeypatch, capsys):
    _run(line, tmp_path, monkeypatch, capsys, fails=fails)


def test_the_examples_are_found():
    """The collection itself: every command's help has examples, and the README has its console lines."""
    examples = help_examples()
    for name in (*COMMANDS, *DELEGATES):
        if name not in ("models", "reproduce"):
            assert any(e.startswith(f"harmonic {name}") or (name == "bench" and "benchmark" in e)
                       for e in examples), name
    assert len(readme_examples(all_lines=True)) >= 10
