"""``harmonic respond``: the steady response to pulse trains, random bands or any excitation file.

:func:`main` parses the arguments, builds the excitation(s) of
:mod:`harmonic.excitation`, runs :func:`harmonic.respond`, prints a summary and
writes the Dataset through :mod:`harmonic.io` (atomic): ``.nc`` (NetCDF, lossless,
:func:`harmonic.io.read` reads it back) or ``.csv`` (tidy long form: one row per
variant, excitation, variable and item, with the units).

Excitation options (one of them):

- ``--pulses peak=500,rate=30,width=4ms[,shape=half-sine,harmonics=60]``: a
  :class:`~harmonic.excitation.PulseTrain`; numbers may carry their unit (``N``,
  ``m/s^2``, ``Hz``, ``s``, ``ms``, ``us``); one of peak, rate, width may be a range
  ``START:STOP:COUNT`` (both ends included), which becomes the ``excitation`` dimension;
- ``--sine frequency=30,amplitude=200`` (peak; ``amplitude=141rms`` an rms value);
- ``--random FILE.csv``: a band table, columns ``f_lo,f_hi,psd`` (Hz, Hz, N^2/Hz or
  (m/s^2)^2/Hz) or ``centre,rms`` (one-third-octave centres [Hz] and RMS values);
- ``--excitation FILE.toml``: one excitation, or several as ``[[excitation]]``
  tables; keys by kind (unknown keys are errors)::

      kind = "pulses"        # peak, rate, width, shape, harmonics, quantity
      kind = "sine"          # frequency, amplitude (peak) or rms, quantity
      kind = "periodic"      # fundamental, harmonics = [[k, re, im], ...], mean, quantity
      kind = "random"        # bands = [[f_lo, f_hi, psd], ...]  or  centres = [...] with rms = [...]; quantity, scale

- ``--recording FILE``: a recorded handle acceleration (:meth:`harmonic.Recording.read`),
  read ``--as periodic`` or ``random`` up to ``--fmax``; a tri-axial one drives
  ``iso10068-x/y/z`` per axis (or ``--variants x=MODEL,y=MODEL,z=MODEL``); see
  :func:`harmonic.cli.exposure.respond_recording`.

``--acceleration`` makes the values a prescribed drive-point acceleration
[m/s^2] (for options without a ``quantity``); ``--sine frequency=30
--acceleration 10`` gives the sine's acceleration amplitude, 10 m/s^2 rms (a bare
number is rms, as ISO 5349 states vibration; ``14.1peak`` a peak amplitude). Errors: one line
``harmonic: error: ...``, exit status 2, nothing written.
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from pathlib import Path

import numpy as np

from ..errors import HarmonicError
from ..io.inputs import short
from .options import (ErrorParser, add_quiet, add_tool_mass, guard, inputs_of, parse_amplitude,  # one-line errors
                      variants_help, window_seconds)

__all__ = ["main", "build_parser", "parse_pulses", "parse_sine", "read_bands", "read_excitation", "check_work",
           "MAX_BANDS", "MAX_HARMONICS", "MAX_EXCITATIONS", "MAX_LINES"]

_EXAMPLES = """\
examples:
  harmonic respond --variants all --pulses peak=500,rate=30,width=4ms
  harmonic respond --pulses peak=500,rate=20:60:9,width=4ms,shape=rectangular,harmonics=100 --out rates.nc
  harmonic respond --pulses peak=50,rate=30,width=4ms --acceleration       # 50 m/s^2 pulses at the handle
  harmonic respond --random grinder.csv --out band.csv                    # f_lo,f_hi,psd or centre,rms
  harmonic respond --excitation tools.toml --static                       # mean force: static deflection
  harmonic respond --recording grinder.csv --as periodic --out grinder.nc   # x/y/z -> iso10068-x/y/z
  harmonic plot respond.nc
"""

#: Largest band table (rows), harmonic list of one excitation and number of excitations (a file, or a
#: START:STOP:COUNT range), sized before anything is allocated; and the most harmonic lines of one run (summed
#: over excitations; about 25 us each and variant, 1e6 lines about 25 s) - what a run of seconds to a minute holds.
MAX_BANDS, MAX_HARMONICS, MAX_EXCITATIONS, MAX_LINES = 10_000, 1_000_000, 2_000, 1_000_000

_UNITS = {"": 1.0, "n": 1.0, "hz": 1.0, "s": 1.0, "ms": 1e-3, "us": 1e-6, "m/s^2": 1.0, "m/s2": 1.0}


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``harmonic respond``.

    Examples
    --------
    >>> a = build_parser().parse_args(["--pulses", "peak=500,rate=30,width=4ms"])
    >>> a.pulses, a.out, a.variants
    ('peak=500,rate=30,width=4ms', 'respond.nc', 'all')
    """
    p = ErrorParser(prog="harmonic respond", formatter_class=argparse.RawDescriptionHelpFormatter,
                description="Steady response of the models to an impact-tool pulse train, a sine, a random "
                            "band spectrum or an excitation file: the paper's RMS powers (inertia, loss, "
                            "elasticity per point, total, shares), input and absorbed power per element and "
                            "segment, and the unweighted and ISO 5349-1 Wh-weighted RMS acceleration of the "
                            "handle. Closed form: exact for sines, pulse trains of a force and given harmonics, to 1e-11 "
                            "(random).",
                epilog=_EXAMPLES)
    p.add_argument("--variants", default="all", metavar="LIST",
                   help=variants_help())
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--pulses", metavar="SPEC", help="peak=P,rate=HZ,width=W[,shape=half-sine|rectangular|"
                                                    "triangular,harmonics=H] (default shape half-sine; the response is exact, H (default 60) "
                                                    "only sizes the spectrum outputs)")
    g.add_argument("--sine", metavar="SPEC", help="frequency=HZ,amplitude=A: A a bare number or 200peak is a peak "
                                                  "amplitude, 141rms an rms value (or give the amplitude as "
                                                  "--acceleration A)")
    g.add_argument("--random", metavar="FILE.csv", help="band table: f_lo,f_hi,psd or centre,rms columns")
    g.add_argument("--excitation", metavar="FILE.toml", help="excitation file (see 'harmonic respond --help')")
    g.add_argument("--recording", metavar="FILE", help="a recorded handle acceleration (.csv/.tsv, .wav, .nc, "
                                                       ".zarr), prescribed at the drive point; a tri-axial one "
                                                       "drives iso10068-x/y/z (or --variants x=MODEL,y=...,z=...)")
    p.add_argument("--as", dest="as_", choices=("periodic", "random"), default=None,
                   help="--recording: read it as one period (its FFT lines) or as stationary (Welch band PSD; "
                        "default)")
    p.add_argument("--fmax", type=float, default=None, metavar="HZ",
                   help="--recording: highest frequency used (default 1412.5 Hz, the top of the 1250 Hz band)")
    p.add_argument("--acceleration", nargs="?", const=True, default=None, metavar="A",
                   type=_acceleration,
                   help="the excitation is a prescribed drive-point acceleration [m/s^2], not a force [N]; with "
                        "--sine, A is its amplitude: a bare number or 10rms an rms value (as ISO 5349 states "
                        "vibration), 14.1peak a peak amplitude")
    p.add_argument("--static", action="store_true",
                   help="add the static deflection of the mean force (the feed force) to the displacement")
    add_tool_mass(p, default=6.0)
    p.add_argument("--window", type=window_seconds, default=None, metavar="T",
                   help="RMS and means over [0, T] s of the response from rest (periodic forces only); "
                        "default: steady state")
    p.add_argument("--out", default="respond.nc", metavar="PATH",
                   help="output file: .nc (NetCDF, lossless) or .csv (tidy table) (default: respond.nc)")
    add_quiet(p)
    return p


def _acceleration(text: str) -> tuple[float, str]:
    """argparse type of ``--acceleration A``: ``(value, "rms" | "peak")``, a bare number rms."""
    return parse_amplitude(text, default="rms")


def _number(text: str, key: str) -> float:
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*([a-zA-Z/^0-9]*)\s*", text)
    if not m:
        raise HarmonicError(f"{key}: not a number, got {text!r}")
    unit = m.group(2).lower()
    if unit not in _UNITS:
        raise HarmonicError(f"{key}: unknown unit {m.group(2)!r} in {text!r} (use N, m/s^2, Hz, s, ms, us)")
    try:
        return float(m.group(1)) * _UNITS[unit]
    except ValueError:
        raise HarmonicError(f"{key}: not a number, got {text!r}") from None


def _value(text: str, key: str):
    """A number, or START:STOP:COUNT -> an array (linear, both ends)."""
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise HarmonicError(f"{key}: a range is START:STOP:COUNT, got {text!r}")
        start, stop = _number(parts[0], key), _number(parts[1], key)
        try:
            count = int(parts[2])
        except ValueError:
            raise HarmonicError(f"{key}: COUNT must be a whole number, got {parts[2]!r}") from None
        if count < 2:
            raise HarmonicError(f"{key}: COUNT must be >= 2, got {count}")
        if count > MAX_EXCITATIONS:
            raise HarmonicError(f"{key}: COUNT {count} is more than the {MAX_EXCITATIONS} excitations one run "
                                "may have (split the range over several runs)")
        return np.linspace(start, stop, count)
    return _number(text, key)


def _spec(text: str, allowed: tuple, option: str) -> dict:
    out = {}
    for item in text.split(","):
        if not item.strip():
            continue
        if "=" not in item:
            raise HarmonicError(f"{option}: expected key=value, got {item.strip()!r}")
        k, v = (s.strip() for s in item.split("=", 1))
        if k not in allowed:
            raise HarmonicError(f"{option}: unknown key {k!r} (known: {', '.join(allowed)})")
        if k in out:
            raise HarmonicError(f"{option}: {k} given twice")
        out[k] = v
    return out


#: A pulse width without a unit above this [s] is refused: a tool's pulses last microseconds to milliseconds.
WIDTH_WITHOUT_UNIT = 0.1


def _check_width(text: str, width, rate) -> None:
    """Refuse a unit-less ``width`` above :data:`WIDTH_WITHOUT_UNIT` (read as seconds), suggesting ``ms``."""
    if re.search(r"[a-zA-Z]", text.split(":")[0]) or ":" in text:
        return
    w = float(np.max(width))
    period = 1.0 / float(np.max(rate))
    if w > WIDTH_WITHOUT_UNIT or w >= period:
        raise HarmonicError(f"--pulses width={text} has no unit and is read as {w:g} s, "
                            f"{'longer than the period 1/rate = ' + format(period * 1e3, '.3g') + ' ms' if w >= period else 'far longer than a pulse'}"
                            f": did you mean width={text}ms? (give the unit: s, ms or us)")


def parse_pulses(text: str, *, quantity: str = "force"):
    """The PulseTrain of a ``--pulses`` spec.

    Examples
    --------
    >>> p = parse_pulses("peak=500,rate=30,width=4ms,harmonics=100")
    >>> p.label, p.harmonics
    ('half-sine pulses 500 N, 30 Hz, 4 ms', 100)
    >>> parse_pulses("peak=500,rate=30")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: --pulses: width is missing (give peak, rate and width)
    """
    from ..excitation import PulseTrain

    d = _spec(text, ("peak", "rate", "width", "shape", "harmonics"), "--pulses")
    for k in ("peak", "rate", "width"):
        if k not in d:
            raise HarmonicError(f"--pulses: {k} is missing (give peak, rate and width)")
    kw = {k: _value(d[k], f"--pulses {k}") for k in ("peak", "rate", "width")}
    _check_width(d["width"], kw["width"], kw["rate"])
    if "harmonics" in d:
        try:
            kw["harmonics"] = int(d["harmonics"])
        except ValueError:
            raise HarmonicError(f"--pulses: harmonics must be a whole number, got {short(d['harmonics'])}") from None
        from ..excitation import _check_size

        _check_size(kw["harmonics"], "--pulses")               # the library's memory check, then the run's bound
        if kw["harmonics"] > MAX_HARMONICS:
            raise HarmonicError(f"--pulses: harmonics={kw['harmonics']} is more than the {MAX_HARMONICS} one "
                                "excitation may have")
    if "shape" in d:
        kw["shape"] = d["shape"]
    return PulseTrain(**kw, quantity=quantity)


def parse_sine(text: str, *, quantity: str = "force", amplitude: tuple[float, str] | None = None):
    """The Sine of a ``--sine frequency=HZ[,amplitude=A]`` spec; A is peak unless it ends in ``rms``.

    ``amplitude``, ``(value, "rms" | "peak")``, is the ``--acceleration A`` value, used where the spec has none.

    Examples
    --------
    >>> parse_sine("frequency=30,amplitude=10rms", quantity="acceleration").label
    'sine 30 Hz, 10 m/s^2 rms'
    >>> parse_sine("frequency=30,amplitude=200").label
    'sine 30 Hz, 200 N peak'
    """
    from ..excitation import Sine

    d = _spec(text, ("frequency", "amplitude"), "--sine")
    if "frequency" not in d:
        raise HarmonicError("--sine: frequency is missing")
    kw = {"frequency": _value(d["frequency"], "--sine frequency")}
    if "amplitude" in d:
        if amplitude is not None:
            raise HarmonicError("--sine: give the amplitude in --sine or as --acceleration A, not both")
        text_a = d["amplitude"].strip()
        basis = "rms" if text_a.lower().endswith("rms") else "amplitude"
        text_a = re.sub(r"(?i)\s*(rms|peak)$", "", text_a)
        kw[basis] = _value(text_a, "--sine amplitude")
    elif amplitude is not None:
        kw["rms" if amplitude[1] == "rms" else "amplitude"] = amplitude[0]
    else:
        raise HarmonicError("--sine: amplitude is missing (give frequency=HZ,amplitude=A, or --acceleration A)")
    return Sine(**kw, quantity=quantity)


def read_bands(path, *, quantity: str = "force"):
    """RandomBands from a CSV band table (``f_lo,f_hi,psd`` or ``centre,rms`` header; ``#`` comments).

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "b.csv")
    >>> _ = open(p, "w").write("f_lo,f_hi,psd\\n10,100,2\\n100,1000,0.5\\n")
    >>> read_bands(p).label
    'random 2 bands 10-1000 Hz, 25.1 N rms'
    """
    from ..excitation import RandomBands

    from ..io.inputs import read_text

    path = Path(path)
    text = read_text(path, option="--random")
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    if len(lines) > MAX_BANDS + 1:
        raise HarmonicError(f"--random: {str(path)!r} has {len(lines) - 1} bands, more than the {MAX_BANDS} "
                            "a band table may have (merge neighbouring bands)")
    try:
        rows = list(csv.reader(lines))
    except csv.Error as e:
        raise HarmonicError(f"--random: {str(path)!r}: {e}") from None
    if not rows:
        raise HarmonicError(f"--random: {str(path)!r} is empty")
    header = [re.sub(r"[_ ]?\[?(hz|n\^?2/hz|.*/hz)\]?$", "", h.strip().lower()) for h in rows[0]]
    body = rows[1:]

    def column(name):
        i = header.index(name)
        out = []
        for n, r in enumerate(body, start=2):
            try:
                out.append(float(r[i]))
            except (ValueError, IndexError):
                raise HarmonicError(f"--random: {str(path)!r} row {n}: {name} is not a number, got "
                                    f"{short(r[i]) if i < len(r) else 'nothing'}") from None
        return out

    def nonzero(values, name):
        if values and not any(v != 0 for v in values):
            raise HarmonicError(f"--random: every {name} of {str(path)!r} is 0: a spectrum without power "
                                "has nothing to respond to")
        return values

    if header[:3] == ["f_lo", "f_hi", "psd"] and len(header) == 3:
        return RandomBands(list(zip(column("f_lo"), column("f_hi"), nonzero(column("psd"), "psd"))),
                           quantity=quantity)
    if header[:2] == ["centre", "rms"] and len(header) == 2:
        return RandomBands.third_octave(column("centre"), nonzero(column("rms"), "rms"), quantity=quantity)
    raise HarmonicError(f"--random: {str(path)!r} needs the header f_lo,f_hi,psd or centre,rms; its first "
                        f"line ({len(rows[0])} fields) is not one of them")


def _bad_table(path, i):
    raise HarmonicError(f"{path.name}: excitation {i + 1} must be a table [[excitation]]")


_KEYS = {"pulses": ("kind", "peak", "rate", "width", "shape", "harmonics", "quantity"),
         "sine": ("kind", "frequency", "amplitude", "rms", "quantity"),
         "periodic": ("kind", "fundamental", "harmonics", "mean", "quantity"),
         "random": ("kind", "bands", "centres", "rms", "quantity", "scale")}


def _one(table: dict, where: str, quantity: str):
    from ..excitation import Periodic, PulseTrain, RandomBands, Sine

    kind = table.get("kind")
    if not isinstance(kind, str) or kind not in _KEYS:
        raise HarmonicError(f"{where}kind must be one of {', '.join(_KEYS)}, got {short(kind)}")
    unknown = [k for k in table if k not in _KEYS[kind]]
    if unknown:
        raise HarmonicError(f"{where}unknown key {unknown[0]!r} for kind {kind!r} (known: "
                            f"{', '.join(_KEYS[kind][1:])})")
    kw = {k: v for k, v in table.items() if k != "kind"}
    kw.setdefault("quantity", quantity)
    try:
        if kind == "pulses":
            return PulseTrain(**kw)
        if kind == "sine":
            return Sine(**kw)
        if kind == "periodic":
            return Periodic(harmonics=_harmonics(kw.pop("harmonics", None), where), **kw)
        if "centres" in kw or "rms" in kw:
            if "bands" in kw:
                raise HarmonicError(f"{where}give bands or centres with rms, not both")
            r = RandomBands.third_octave(kw.pop("centres", []), kw.pop("rms", []), quantity=kw.pop("quantity"))
            return RandomBands(r.bands, quantity=r.quantity, **kw)
        return RandomBands(kw.pop("bands", []), **kw)
    except HarmonicError as e:
        raise HarmonicError(str(e) if str(e).startswith(where) else f"{where}{e}") from None
    except (TypeError, ValueError, OverflowError) as e:       # a value of the wrong type: one line, cut short
        raise HarmonicError(f"{where}{str(e)[:120]}") from None


def _number_of(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _harmonics(h, where: str) -> dict:
    """``[[k, re], [k, re, im], ...]`` -> ``{k: re + i im}``: k a whole number >= 1, each k once, numbers."""
    if not isinstance(h, list) or not all(isinstance(r, list) and len(r) in (2, 3) for r in h):
        raise HarmonicError(f"{where}harmonics must be a list of [k, re] or [k, re, im], got {short(h)}")
    if len(h) > MAX_HARMONICS:
        raise HarmonicError(f"{where}{len(h)} harmonics, more than the {MAX_HARMONICS} an excitation may have")
    out = {}
    for n, r in enumerate(h, start=1):
        k = r[0]
        if not _number_of(k) or k != int(k) or k < 1:
            raise HarmonicError(f"{where}harmonics row {n}: k must be a whole number >= 1, got {short(k)}")
        if not all(_number_of(x) for x in r[1:]):
            raise HarmonicError(f"{where}harmonics row {n}: re and im must be numbers, got {short(r[1:])}")
        if int(k) in out:
            raise HarmonicError(f"{where}harmonics row {n}: harmonic k = {int(k)} given twice")
        out[int(k)] = complex(r[1], r[2] if len(r) == 3 else 0.0)
    return out


def read_excitation(path, *, quantity: str = "force"):
    """The excitation (or list of excitations, ``[[excitation]]``) of a TOML file.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "e.toml")
    >>> _ = open(p, "w").write('kind = "pulses"\\npeak = 500\\nrate = 30\\nwidth = 0.004\\nsize = 1\\n')
    >>> read_excitation(p)
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: e.toml: unknown key 'size' for kind 'pulses' (known: peak, rate, width, shape, harmonics, quantity)
    """
    from ..modelfile import tomllib

    from ..io.inputs import read_text

    path = Path(path)
    text = read_text(path, option="--excitation")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise HarmonicError(f"{path.name}: {str(e).splitlines()[0]}") from None
    except RecursionError:
        raise HarmonicError(f"{path.name}: nested too deeply (an excitation file is a few flat tables)") from None
    if "excitation" in data:
        extra = [k for k in data if k != "excitation"]
        if extra or not isinstance(data["excitation"], list):
            raise HarmonicError(f"{path.name}: with [[excitation]] tables nothing else may be at the top level "
                                f"(got {extra[0] if extra else 'excitation = ...'!r})")
        if len(data["excitation"]) > MAX_EXCITATIONS:
            raise HarmonicError(f"{path.name}: {len(data['excitation'])} excitations, more than the "
                                f"{MAX_EXCITATIONS} one file may have")
        return [_one(t, f"{path.name}: excitation {i + 1}: ", quantity) if isinstance(t, dict) else
                _bad_table(path, i) for i, t in enumerate(data["excitation"])]
    return _one(data, f"{path.name}: ", quantity)


def _lines(exc) -> int:
    """Harmonic lines of an excitation (summed over the values of its array parameter; a random band: 1)."""
    from ..excitation import Periodic, PulseTrain

    values = max([len(getattr(exc, p)) for p in exc.PARAMETERS if isinstance(getattr(exc, p), tuple)] or [1])
    per = exc.harmonics if isinstance(exc, PulseTrain) else len(exc.harmonics) if isinstance(exc, Periodic) else 1
    return int(values) * int(per)


def check_work(excitations) -> None:
    """Refuse in one line a run of more than :data:`MAX_EXCITATIONS` excitations or :data:`MAX_LINES` harmonic lines.

    Examples
    --------
    >>> from harmonic.excitation import PulseTrain
    >>> check_work([PulseTrain(peak=500, rate=30, width=0.004, harmonics=600_000)] * 2)
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: the run has 1200000 harmonic lines (2 excitations), more than the 1000000 one run may have: ask for fewer harmonics or excitations
    """
    excitations = list(excitations)
    count = sum(max([len(getattr(e, p)) for p in e.PARAMETERS if isinstance(getattr(e, p), tuple)] or [1])
                for e in excitations)
    if count > MAX_EXCITATIONS:
        raise HarmonicError(f"the run has {count} excitations, more than the {MAX_EXCITATIONS} one run may have")
    lines = sum(_lines(e) for e in excitations)
    if lines > MAX_LINES:
        raise HarmonicError(f"the run has {lines} harmonic lines ({count} excitations), more than the {MAX_LINES} "
                            "one run may have: ask for fewer harmonics or excitations")


#: The frequency range [Hz] in which the catalog's models are valid (ISO 10068: 10-500 Hz).
VALID_RANGE = (10.0, 500.0)


def _notice_validity(ds) -> None:
    """One notice line on stderr when an excitation's lines reach past :data:`VALID_RANGE` by more than 2x."""
    lines = np.asarray(ds["line_frequency"].values, dtype=float) if "line_frequency" in ds else np.array([])
    amp = np.asarray(ds["excitation_amplitude"].values) if "excitation_amplitude" in ds else None
    if amp is not None and amp.shape == lines.shape:
        lines = lines[np.abs(amp) > 0]
    lines = lines[np.isfinite(lines) & (lines > 0)]
    if lines.size and (lines.max() > 2 * VALID_RANGE[1] or lines.min() < VALID_RANGE[0] / 2):
        print(f"harmonic: notice: the excitation has lines from {lines.min():.3g} to {lines.max():.3g} Hz; the "
              f"models are valid over {VALID_RANGE[0]:g}-{VALID_RANGE[1]:g} Hz (ISO 10068)", file=sys.stderr)


def _run(argv) -> int:
    from .. import io
    from ..respond import respond

    args = build_parser().parse_args(argv)
    quantity = "acceleration" if args.acceleration is not None else "force"
    value = None if args.acceleration is None or args.acceleration is True else args.acceleration
    if value is not None and args.sine is None:
        raise HarmonicError("--acceleration A: a value is for --sine; with --pulses, --random or --excitation give "
                            "--acceleration alone (the spec's values are then accelerations)")
    target = io.check_target(args.out, inputs=inputs_of(args))
    if args.recording is not None:
        from .exposure import respond_recording

        return respond_recording(args, target)
    if args.as_ is not None or args.fmax is not None:
        raise HarmonicError("--as and --fmax go with --recording")
    if args.pulses is not None:
        exc = parse_pulses(args.pulses, quantity=quantity)
    elif args.sine is not None:
        exc = parse_sine(args.sine, quantity=quantity, amplitude=value)
    elif args.random is not None:
        exc = read_bands(args.random, quantity=quantity)
    else:
        exc = read_excitation(args.excitation, quantity=quantity)
    check_work(exc if isinstance(exc, list) else [exc])
    from .overflow import respond_overflow

    def respond_at(e):
        return respond(args.variants, e, tool_mass=args.tool_mass, static=args.static, window=args.window)

    ds = respond_overflow(lambda: respond_at(exc), exc, respond_at)     # a huge amplitude: named an overflow
    _notice_validity(ds)
    measure = "steady state" if args.window is None else f"window {args.window:g} s from rest"
    print(f"responded {ds.sizes['variant']} variants x {ds.sizes['excitation']} excitations, {measure}, "
          f"tool mass {args.tool_mass:g} kg, static force {ds.attrs['static']}")
    width = max(8, *(len(str(v)) for v in ds.variant.values))
    for j, label in enumerate(ds.excitation.values):
        print(f"{label}:")
        print(f"  {'variant':<{width}}  {'input [W]':>10}  {'absorbed: shoulder-arm / elbow-forearm-wrist / hand-tool [%]':>60}"
              f"  {'a_rms [m/s^2]':>13}  {'a_hw [m/s^2]':>12}  {'paper total [W]':>15}")
        for i, v in enumerate(ds.variant.values):
            one = ds.isel(variant=i, excitation=j, frequency=0)
            seg = one.absorbed_segment.values
            share = " / ".join("-" if np.isnan(x) else f"{100 * x / float(one.input_power):.1f}" for x in seg)
            print(f"  {str(v):<{width}}  {float(one.input_power):>10.4g}  {share:>60}  "
                  f"{float(one.a_rms):>13.4g}  {float(one.a_hw):>12.4g}  {float(one.total):>15.4g}")
    print("input: time-mean power the tool puts into the body; absorbed: its share dissipated in each segment; "
          "paper total: the paper's RMS bookkeeping of inertia, loss and elasticity (eq. 4.2-4.8), not absorbed")
    sys.stdout.flush()               # a full or closed stdout fails here, before the file is published
    io.write(ds, target)
    kind = "NetCDF; read with harmonic.io.read" if target.suffix.lower() == ".nc" else "CSV, tidy long form"
    print(f"wrote {target} ({kind})")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``harmonic respond``; 0 on success, 2 on a user mistake (one line on stderr).

    Examples
    --------
    >>> main(["--pulses", "peak=500,rate=30,width=40ms", "--out", "x.nc"])
    2
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    return guard(lambda: _run(argv), oserror=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
