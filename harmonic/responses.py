"""Biodynamic responses and the true power flow, as one Dataset (user guide: :doc:`/guide/biodynamics`).

:func:`responses` returns, for a sine force ``F0 sin(wt)`` on the drive point d
(or the force amplitude per frequency that gives d a prescribed acceleration
amplitude, ``acceleration=A``), steady state, with ``z(t) = Im(Z e^{iwt})``:

dims ``variant``, ``frequency`` [Hz], ``point`` (1-based), ``element`` (1-based,
in model-file order), ``segment`` (:data:`harmonic.model.SEGMENTS`), ``term``
(:data:`harmonic.quantities.ROW_TERMS`) and ``via``
(:data:`harmonic.quantities.EXCHANGES`); variants with fewer points or elements
are padded with NaN (``""`` in the string coordinates), as :func:`harmonic.sweep`.

- ``displacement`` [m], ``velocity`` [m/s], ``acceleration`` [m/s^2]
  (variant, frequency, point): complex amplitudes, ``V = i w Z``, ``A = -w^2 Z``;
- ``impedance`` (variant, frequency): driving-point mechanical impedance
  ``F / V_d`` [N s/m], complex; ``apparent_mass``: ``F / A_d`` [kg], complex;
- ``transmissibility`` (variant, frequency, point): ``V_j / V_d`` [1], complex;
- ``force_amplitude`` (variant, frequency): the force amplitude F0 [N] (constant
  for a prescribed force; ``A / |w^2 H_d|`` for a prescribed acceleration);
- ``input_power`` (variant, frequency): time mean ``<F z'_d>`` [W];
- ``absorbed`` (variant, frequency, element): time-mean power dissipated in the
  element's damper, ``c_e w^2 |Z_a - Z_b|^2 / 2`` [W] (vibration power absorption);
  ``absorbed_segment`` (variant, frequency, segment): its sum over the elements of
  each body segment [W] (rule: :func:`harmonic.quantities.element_segments`; NaN
  for a segment a variant has no element in);
- the energy equation of every row j (eq. 3.3, 3.4): ``row_mean``, ``row_rms``
  [W] (real) and ``row_ac`` [W] (complex) with dims (variant, frequency, point,
  term), term = ``inertia`` ``m_j z''_j z'_j``, ``loss`` ``C_jj z'_j^2``,
  ``elasticity`` ``K_jj z_j z'_j`` (the paper's three diagonal terms; their RMS
  is :func:`harmonic.sweep`'s steady value) and ``forcing`` ``F_j z'_j`` (the
  right-hand side); ``exchange_mean``, ``exchange_rms``, ``exchange_ac`` with dims
  (variant, frequency, point, element, via): the terms of row j due to element
  e = j-k, via ``damper`` ``-c_e z'_k z'_j`` and via ``spring`` ``-k_e z_k z'_j``
  (NaN where e does not join j to another point). Each term is
  ``mean + Re(ac e^{2iwt})``; its RMS is ``sqrt(mean^2 + |ac|^2 / 2)``. Row j
  balances at every instant:
  ``sum_terms(inertia, loss, elasticity) + sum_{element, via} exchange = forcing``,
  in the means and in the 2w amplitudes; :func:`balance` gives the residuals.

Coordinates: those of the sweep (``point_name``, ``point_id``, ``point_segment``,
``model_name``, ``drive_point``) and ``element_id``
(the model file's element name), ``element_between`` (``"a-b"``),
``element_segment`` (variant, element). Global attrs: ``excitation``
(``"force"`` or ``"acceleration"``), ``force_amplitude`` [N] (force only) or
``acceleration`` [m/s^2] (acceleration only), ``tool_mass`` [kg], ``measure``
(``"steady"``), ``kind = "responses"``, ``excitation_description`` and
``harmonic_version`` (the names of :mod:`harmonic.contract`).

The formulas are those of :mod:`harmonic.quantities` (derived in :doc:`/guide/biodynamics`); this
module only lays them out.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import xarray as xr

from ._version import __version__
from .errors import HarmonicError
from .finite import check_result
from .model import SEGMENTS, Model
from .quantities import (EXCHANGES, ROW_TERMS, element_ends, element_segments, force_for_acceleration, row_terms,
                         sine_quantities, term_rms, unit_response)
from .sweep import (DEFAULT_FORCE, PAPER_FREQUENCIES, acceleration_description, at_acceleration, check_frequency,
                    excitation, force_description, model_arrays, resolve_variants)

__all__ = ["responses", "responses_bytes", "check_responses_size", "balance", "excitation", "at_acceleration", "DEFAULT_FORCE"]

def _attrs(name: str, units: str) -> dict:
    return {"long_name": name, "units": units}


def _one(model: Model, omega: np.ndarray, force: float | None, acceleration: float | None, f=None) -> dict:
    """All arrays of one variant (unpadded): (F,), (F, n), (F, e), ... see the module docstring."""
    m, C, K = model_arrays(model)
    d = model.drive_index
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            H = unit_response(m, C, K, omega, d)                                      # (F, n) [m/N]
    except np.linalg.LinAlgError:
        raise HarmonicError(f"{model.id or model.name!r}: the dynamic stiffness is singular at one of the "
                            "frequencies (an undamped resonance): the response is not finite") from None
    Hd = H[:, d]
    bad = ~(np.isfinite(H).all(axis=-1) & (Hd != 0))
    if bad.any():
        hz = float(omega[bad][0] / (2 * np.pi)) if f is None else float(np.asarray(f)[bad][0])
        raise HarmonicError(f"frequency {hz!r} Hz: the response of {model.id or model.name!r} is not finite "
                            "(an undamped resonance, or a force, mass or frequency beyond double precision)")
    F0 = (np.full(omega.shape, force) if acceleration is None
          else force_for_acceleration(Hd, omega, acceleration))                      # (F,) [N]
    q = sine_quantities(H, omega, F0, model.dampings, model.incidence(), d, segments=element_segments(model),
                        names=SEGMENTS)
    Z = q["displacement"]
    ends = element_ends(model)
    fvec = np.zeros(Z.shape)
    fvec[:, d] = F0
    row_mean, row_ac, ex_mean, ex_ac = row_terms(Z, omega, m, C, K, ends, model.dampings, model.stiffnesses, fvec)
    w = omega[:, None]
    return {
        "displacement": Z, "velocity": 1j * w * Z, "acceleration": -np.square(w) * Z,
        **{k: q[k] for k in ("impedance", "apparent_mass", "transmissibility", "force_amplitude", "input_power",
                             "absorbed", "absorbed_segment")},
        "row_mean": row_mean, "row_ac": row_ac, "row_rms": term_rms(row_mean, row_ac),
        "exchange_mean": ex_mean, "exchange_ac": ex_ac, "exchange_rms": term_rms(ex_mean, ex_ac),
    }


#: name -> (dims, long_name, units, complex?)
_VARS = {
    "displacement": (("variant", "frequency", "point"),
                     "Complex displacement amplitude, z(t) = Im(Z exp(i 2 pi f t))", "m", True),
    "velocity": (("variant", "frequency", "point"), "Complex velocity amplitude V = i w Z", "m/s", True),
    "acceleration": (("variant", "frequency", "point"), "Complex acceleration amplitude A = -w^2 Z", "m/s^2", True),
    "impedance": (("variant", "frequency"), "Driving-point mechanical impedance F / V_drive", "N s/m", True),
    "apparent_mass": (("variant", "frequency"), "Apparent mass F / A_drive", "kg", True),
    "transmissibility": (("variant", "frequency", "point"), "Velocity transmissibility V_j / V_drive", "1", True),
    "force_amplitude": (("variant", "frequency"), "Force amplitude F0 on the drive point", "N", False),
    "input_power": (("variant", "frequency"), "Input power, time mean <F dz_drive/dt>", "W", False),
    "absorbed": (("variant", "frequency", "element"),
                 "Power absorbed in the element's damper, time mean c w^2 |Z_a - Z_b|^2 / 2 (VPA)", "W", False),
    "absorbed_segment": (("variant", "frequency", "segment"),
                         "Power absorbed in the body segment's dampers, time mean", "W", False),
    "row_mean": (("variant", "frequency", "point", "term"), "Time mean of the term of row j (eq. 3.3, 3.4)",
                 "W", False),
    "row_rms": (("variant", "frequency", "point", "term"), "RMS of the term of row j (eq. 3.3, 3.4)", "W", False),
    "row_ac": (("variant", "frequency", "point", "term"),
               "Complex 2w amplitude of the term of row j: term = mean + Re(ac exp(2 i w t))", "W", True),
    "exchange_mean": (("variant", "frequency", "point", "element", "via"),
                      "Time mean of the exchange term of row j with element e (-c_e v_k v_j, -k_e z_k v_j)",
                      "W", False),
    "exchange_rms": (("variant", "frequency", "point", "element", "via"),
                     "RMS of the exchange term of row j with element e", "W", False),
    "exchange_ac": (("variant", "frequency", "point", "element", "via"),
                    "Complex 2w amplitude of the exchange term of row j with element e", "W", True),
}


def responses_bytes(nvariants: int, nfrequencies: int, npoints: int, nelements: int) -> float:
    """Peak memory [bytes] of :func:`responses`: 3.5 times its Dataset (measured: 3.1 at 2,000 frequencies, 2.0 at 20,000).

    The Dataset holds per (variant, frequency) the complex displacement,
    velocity, acceleration, transmissibility and row AC terms (8n values), the
    complex exchanges (2ne), two complex scalars, and in floats the row means and
    RMS (8n), exchange means and RMS (4ne), absorbed powers (e) and a few scalars.

    Examples
    --------
    >>> round(responses_bytes(5, 1000, 4, 5) / 1e6, 1)     # MB
    37.7
    """
    n, e = npoints, nelements
    per = 16.0 * (8 * n + 2 + 2 * n * e) + 8.0 * (8 * n + 4 * n * e + e + 4)
    return 3.5 * per * float(nvariants) * float(nfrequencies)


def check_responses_size(models, nfrequencies: int) -> None:
    """Refuse in one line a :func:`responses` request that would not fit in memory (before allocating)."""
    from .limits import check_memory

    n = max(m.n for m in models)
    e = max(len(m.elements) for m in models)
    check_memory(responses_bytes(len(models), nfrequencies, n, e),
                 what=f"the responses ({len(models)} variants x {nfrequencies} frequencies x {n} points)",
                 hint="ask for fewer frequencies (--points) or variants")


def responses(variants="all", frequency: Iterable[float] | float = PAPER_FREQUENCIES, *, force: float | None = None,
              acceleration: float | None = None, tool_mass: float | None = None) -> xr.Dataset:
    """Driving-point impedance, apparent mass, transmissibility, input and absorbed power, every row's energy terms.

    Parameters
    ----------
    variants : "all", str, path, Model or list of them
        As in :func:`harmonic.sweep` (``"all"``: the paper's five systems).
    frequency : float or sequence of float
        Excitation frequencies [Hz], each > 0 (default: the paper's 16, 30, 60, 90 Hz).
    force : float or None, keyword-only
        Amplitude F0 of the sine force on the drive point [N]; None: 200 N (the
        paper's) unless ``acceleration`` is given.
    acceleration : float or None, keyword-only
        Prescribed peak acceleration amplitude of the drive point [m/s^2]: at each
        frequency F0 = A / |w^2 H_d|, ``H_d`` the unit-force displacement of the drive point,
        so that ``|w^2 Z_d| = A`` (:doc:`/guide/excitations`). Excludes ``force``.
        With ``tool_mass=0`` this is the ISO 10068 measurement set-up.
    tool_mass : float or None, keyword-only
        Tool mass on the drive point [kg] of every variant. None (the default): a
        Model keeps its own tool mass; catalog names and model files get the paper's 6 kg.

    Returns
    -------
    xarray.Dataset
        See the module docstring.

    Raises
    ------
    HarmonicError
        Both ``force`` and ``acceleration``; a value not > 0 and finite; an unknown
        variant; a frequency <= 0 (one line).

    Examples
    --------
    >>> ds = responses("iso10068-z", [16.0], tool_mass=0.0)
    >>> z = ds.impedance.sel(variant="iso10068-z", frequency=16.0)
    >>> round(float(abs(z)), 2), round(float(np.degrees(np.angle(z))), 2)   # N s/m, deg
    (208.6, 22.52)
    >>> bool(np.isclose(ds.input_power, ds.absorbed.sum("element"), rtol=1e-12).all())
    True
    """
    f = check_frequency(frequency)
    force, acceleration = excitation(force, acceleration)
    models = resolve_variants(variants, tool_mass=tool_mass)
    check_responses_size(models, f.size)           # before any array of the result is allocated
    masses = sorted({m.tool_mass for m in models})
    tool_mass = masses[0] if len(masses) == 1 else [m.tool_mass for m in models]
    omega = 2.0 * np.pi * f
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):   # the result is checked (check_result)
        parts = [_one(model, omega, force, acceleration, f) for model in models]
    V, F = len(models), f.size
    nmax = max(m.n for m in models)
    emax = max(len(m.elements) for m in models)
    sizes = {"variant": V, "frequency": F, "point": nmax, "element": emax, "segment": len(SEGMENTS),
             "term": len(ROW_TERMS), "via": len(EXCHANGES)}
    data = {}
    for name, (dims, long_name, units, is_complex) in _VARS.items():
        arr = np.full(tuple(sizes[d] for d in dims), complex(np.nan, np.nan) if is_complex else np.nan,
                      dtype=complex if is_complex else float)
        for i, part in enumerate(parts):
            x = np.asarray(part[name])
            arr[(i, *(slice(0, s) for s in x.shape))] = x
        data[name] = (dims, arr, _attrs(long_name, units))

    def padded(rows, width):
        return np.array([[*r, *[""] * (width - len(r))] for r in rows], dtype=str).reshape(V, width)

    coords = {
        "variant": ("variant", [m.id or m.name for m in models], {"long_name": "Model variant"}),
        "frequency": ("frequency", f, _attrs("Excitation frequency", "Hz")),
        "point": ("point", np.arange(1, nmax + 1), {"long_name": "Point of reduction (1-based)"}),
        "element": ("element", np.arange(1, emax + 1), {"long_name": "Element (1-based, model-file order)"}),
        "segment": ("segment", list(SEGMENTS), {"long_name": "Body segment"}),
        "term": ("term", list(ROW_TERMS), {"long_name": "Term of row j of the energy equation (eq. 3.3, 3.4)"}),
        "via": ("via", list(EXCHANGES), {"long_name": "Exchange term through the element's damper or spring"}),
        "point_name": (("variant", "point"), padded([m.labels for m in models], nmax),
                       {"long_name": "Point of reduction"}),
        "point_id": (("variant", "point"), padded([m.point_ids for m in models], nmax),
                     {"long_name": "Point id in the model file"}),
        "point_segment": (("variant", "point"), padded([[p.segment or "" for p in m.points] for m in models], nmax),
                          {"long_name": "Body segment of the point"}),
        "element_id": (("variant", "element"), padded([[e.name for e in m.elements] for m in models], emax),
                       {"long_name": "Element name in the model file"}),
        "element_between": (("variant", "element"),
                            padded([[f"{e.between[0]}-{e.between[1]}" for e in m.elements] for m in models], emax),
                            {"long_name": "Ends of the element"}),
        "element_segment": (("variant", "element"), padded([element_segments(m) for m in models], emax),
                            {"long_name": "Body segment the element's absorbed power counts in"}),
        "model_name": ("variant", [m.name for m in models], {"long_name": "Model"}),
        "drive_point": ("variant", [m.drive_index + 1 for m in models], {"long_name": "Drive point (1-based)"}),
    }
    attrs = {"title": "harmonic: biodynamic responses and power flow in hand-arm-tool models",
             "excitation": "force" if acceleration is None else "acceleration"}
    if acceleration is None:
        attrs |= {"force_amplitude": force, "force_amplitude_units": "N",
                  "excitation_description": force_description(force)}
    else:
        attrs |= {"acceleration": acceleration, "acceleration_units": "m/s^2",
                  "excitation_description": acceleration_description(acceleration)}
    attrs |= {"tool_mass": tool_mass, "tool_mass_units": "kg", "measure": "steady",
              "measure_description": "steady state: means and RMS over one period of the periodic response",
              "kind": "responses", "harmonic_version": __version__}
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    check_result(ds)                 # no inf, no stray NaN (an overflow or a 0/0 past double precision)
    return ds


def balance(ds: xr.Dataset) -> xr.Dataset:
    """Residuals of every row's energy equation and of the global balance of a :func:`responses` Dataset.

    Row j: ``r_j(t) = inertia + loss + elasticity + sum of the exchange terms -
    forcing``, which is 0 at every instant (eq. 3.3, 3.4). Global: input power minus
    the sum of the absorbed powers (the First Principle, eq. 2.1, in time mean).

    Returns
    -------
    xarray.Dataset
        - ``row_mean`` (variant, frequency, point) [W]: time mean of r_j;
        - ``row_ac`` (variant, frequency, point) [W]: modulus of its 2w amplitude,
          so ``max_t |r_j(t)| <= |row_mean| + row_ac``;
        - ``row_relative`` (variant, frequency, point) [1]: ``(|row_mean| + row_ac)``
          over the sum of the RMS of the row's terms;
        - ``global_balance`` (variant, frequency) [W]: ``input_power - sum absorbed``;
        - ``global_relative`` [1]: its modulus over the input power;
        - ``rows_to_global`` (variant, frequency) [W]: the sum over the rows of the
          mean of their left-hand sides minus the sum of the absorbed powers (the
          rows add up to the global balance).

    Examples
    --------
    >>> b = balance(responses("all", [16.0, 90.0]))
    >>> bool(b.row_relative.max() < 1e-12), bool(b.global_relative.max() < 1e-12)
    (True, True)
    """
    lhs = ["inertia", "loss", "elasticity"]
    ex_mean = ds.exchange_mean.sum(("element", "via"), skipna=True)
    ex_ac = ds.exchange_ac.sum(("element", "via"), skipna=True)
    r_mean = ds.row_mean.sel(term=lhs).sum("term") + ex_mean - ds.row_mean.sel(term="forcing")
    r_ac = ds.row_ac.sel(term=lhs).sum("term") + ex_ac - ds.row_ac.sel(term="forcing")
    scale = ds.row_rms.sum("term") + ds.exchange_rms.sum(("element", "via"), skipna=True)
    valid = ds.row_mean.sel(term="loss").notnull()
    r_mean, r_ac = r_mean.where(valid), abs(r_ac).where(valid)
    absorbed = ds.absorbed.sum("element", skipna=True)
    glob = ds.input_power - absorbed
    lhs_rows = (ds.row_mean.sel(term=lhs).sum("term") + ex_mean).where(valid).sum("point", skipna=True)
    drop = [c for c in ("term",) if c in r_mean.coords]
    out = xr.Dataset({
        "row_mean": r_mean.drop_vars(drop).assign_attrs(_attrs("Residual of the row's energy equation, time mean",
                                                               "W")),
        "row_ac": r_ac.drop_vars(drop).assign_attrs(_attrs("Residual of the row's energy equation, modulus of its "
                                                           "2w amplitude", "W")),
        "row_relative": ((abs(r_mean) + r_ac) / scale).drop_vars(drop).assign_attrs(
            _attrs("Largest instantaneous row residual over the sum of the RMS of the row's terms", "1")),
        "global_balance": glob.assign_attrs(_attrs("Input power minus the sum of the absorbed powers", "W")),
        "global_relative": (abs(glob) / ds.input_power).assign_attrs(
            _attrs("|input power - sum absorbed| / input power", "1")),
        "rows_to_global": (lhs_rows - absorbed).assign_attrs(
            _attrs("Sum over the rows of their mean left-hand sides minus the sum absorbed", "W")),
    })
    out.attrs = {k: v for k, v in ds.attrs.items() if k != "title"}
    return out
