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
from .options import ErrorParser, add_quiet, add_tool_mass, guard, parse_amplitude, variants_help

__all__ = ["main", "build_parser", "parse_pulses", "parse_sine", "read_bands", "read_excitation"]

_EXAMPLES = """\
examples:
  harmonic respond --variants all --pulses peak=500,rate=30,width=4ms
  harmonic respond --pulses peak=500,rate=20:60:9,width=4ms,shape=rectangular,harmonics=100 --out rates.nc
  harmonic respond --pulses peak=50,rate=30,width=4ms --acceleration       # 50 m/s^2 pulses at the handle
  harmonic respond --random grinder.csv --out grinder.csv                 # f_lo,f_hi,psd or centre,rms
  harmonic respond --excitation tools.toml --static                       # mean force: static deflection
  harmonic respond --recording grinder.csv --as periodic --out grinder.nc   # x/y/z -> iso10068-x/y/z
  harmonic plot respond.nc
"""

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
    g.add_argument("--sine", metavar="SPEC", help="frequency=HZ[,amplitude=A]: A a bare number or 200peak is a peak "
                                                  "amplitude, 141rms an rms value (default: 200 N peak, or "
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
    p.add_argument("--window", type=float, default=None, metavar="T",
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
    if "harmonics" in d:
        try:
            kw["harmonics"] = int(d["harmonics"])
        except ValueError:
            raise HarmonicError(f"--pulses: harmonics must be a whole number, got {d['harmonics']!r}") from None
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

    path = Path(path)
    if not path.is_file():
        raise HarmonicError(f"--random: file {str(path)!r} not found")
    rows = [r for r in csv.reader(line for line in path.read_text().splitlines()
                                  if line.strip() and not line.lstrip().startswith("#"))]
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
                raise HarmonicError(f"--random: {str(path)!r} line {n}: {name} is not a number "
                                    f"({','.join(r)!r})") from None
        return out

    if header[:3] == ["f_lo", "f_hi", "psd"] and len(header) == 3:
        return RandomBands(list(zip(column("f_lo"), column("f_hi"), column("psd"))), quantity=quantity)
    if header[:2] == ["centre", "rms"] and len(header) == 2:
        return RandomBands.third_octave(column("centre"), column("rms"), quantity=quantity)
    raise HarmonicError(f"--random: {str(path)!r} needs the header f_lo,f_hi,psd or centre,rms, got "
                        f"{','.join(rows[0])!r}")


_KEYS = {"pulses": ("kind", "peak", "rate", "width", "shape", "harmonics", "quantity"),
         "sine": ("kind", "frequency", "amplitude", "rms", "quantity"),
         "periodic": ("kind", "fundamental", "harmonics", "mean", "quantity"),
         "random": ("kind", "bands", "centres", "rms", "quantity", "scale")}


def _one(table: dict, where: str, quantity: str):
    from ..excitation import Periodic, PulseTrain, RandomBands, Sine

    kind = table.get("kind")
    if kind not in _KEYS:
        raise HarmonicError(f"{where}kind must be one of {', '.join(_KEYS)}, got {kind!r}")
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
            h = kw.pop("harmonics", None)
            if not isinstance(h, list) or not all(isinstance(r, list) and len(r) in (2, 3) for r in h):
                raise HarmonicError(f"{where}harmonics must be a list of [k, re] or [k, re, im], got {h!r}")
            return Periodic(harmonics={int(r[0]): complex(r[1], r[2] if len(r) == 3 else 0.0) for r in h}, **kw)
        if "centres" in kw or "rms" in kw:
            if "bands" in kw:
                raise HarmonicError(f"{where}give bands or centres with rms, not both")
            r = RandomBands.third_octave(kw.pop("centres", []), kw.pop("rms", []), quantity=kw.pop("quantity"))
            return RandomBands(r.bands, quantity=r.quantity, **kw)
        return RandomBands(kw.pop("bands", []), **kw)
    except TypeError as e:
        raise HarmonicError(f"{where}{e}") from None
    except HarmonicError as e:
        raise HarmonicError(f"{where}{e}") from None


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

    path = Path(path)
    if not path.is_file():
        raise HarmonicError(f"--excitation: file {str(path)!r} not found")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise HarmonicError(f"{path.name}: {e}") from None
    if "excitation" in data:
        extra = [k for k in data if k != "excitation"]
        if extra or not isinstance(data["excitation"], list):
            raise HarmonicError(f"{path.name}: with [[excitation]] tables nothing else may be at the top level "
                                f"(got {extra[0] if extra else 'excitation = ...'!r})")
        return [_one(t, f"{path.name}: excitation {i + 1}: ", quantity) for i, t in enumerate(data["excitation"])]
    return _one(data, f"{path.name}: ", quantity)


def _run(argv) -> int:
    from .. import io
    from ..respond import respond

    args = build_parser().parse_args(argv)
    quantity = "acceleration" if args.acceleration is not None else "force"
    value = None if args.acceleration is None or args.acceleration is True else args.acceleration
    if value is not None and args.sine is None:
        raise HarmonicError("--acceleration A: a value is for --sine; with --pulses, --random or --excitation give "
                            "--acceleration alone (the spec's values are then accelerations)")
    target = io.check_target(args.out)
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
    ds = respond(args.variants, exc, tool_mass=args.tool_mass, static=args.static, window=args.window)
    if target.suffix.lower() == ".csv":
        io.write(ds, target)
    else:
        io.write(ds, target)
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
