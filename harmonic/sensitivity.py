"""Analytic sensitivities of the steady-state RMS powers (and any quantity) to every model parameter.

The normalised sensitivity of a power P to a parameter p is ``S = d ln P / d ln p
= (p / P) dP/dp``: the percentage change of P per percent of p. It is computed
exactly from the same factorisation as the response (direct differentiation),
in steady state.

Derivation
----------
The response solves ``D Z = f`` with ``D = K - w^2 M + i w C`` (eq. 3.1, 3.2), so

    dZ/dp = -D^{-1} (dD/dp) Z,

with, for the signed incidence row ``b_e`` of element e (``K = sum_e k_e b_e b_e^T``,
``C = sum_e c_e b_e b_e^T``):

- body mass of point j:   ``dD/dm_j = -w^2 e_j e_j^T``,
- tool mass (drive d):    ``dD/dm_N = -w^2 e_d e_d^T``,
- stiffness of element e: ``dD/dk_e = b_e b_e^T``,
- damping of element e:   ``dD/dc_e = i w b_e b_e^T``.

All right-hand sides ``(dD/dp) Z`` are stacked and solved in one batched solve.
In steady state the RMS powers of :mod:`harmonic.engine.products` reduce to (``|V| = w|Z|``,
``|A| = w^2 |Z|``; inertia and elasticity products are in quadrature, the loss
product has mean ``C_jj w^2 |Z|^2 / 2``; :doc:`/guide/steady`)

    P_I,j = M_jj w^3 |Z_j|^2 / sqrt(8),
    P_L,j = C_jj w^2 |Z_j|^2 sqrt(3/8),
    P_E,j = K_jj w   |Z_j|^2 / sqrt(8),

i.e. ``P = a_j(p) |Z_j|^2`` with a coefficient that itself depends on the
parameters (``M_jj`` on m_j and, at the drive point, on m_N; ``C_jj = sum c_e b_ej^2``
and ``K_jj = sum k_e b_ej^2`` on the elements at j), hence

    dP/dp = (da_j/dp) |Z_j|^2 + a_j * 2 Re(conj(Z_j) dZ_j/dp).

The totals are sums, ``dP_tot/dp = sum dP/dp``. The force is not listed: every
power scales with F0^2, so ``d ln P / d ln F0 = 2`` exactly. The window measure
(300 s from rest) is not differentiated here.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import xarray as xr

from ._version import __version__
from .assemble import diagonals
from .errors import HarmonicError
from .model import Model
from .engine.products import KINDS
from .engine.steady import check_finite, dynamic_stiffness, steady_batch
from .study import order_parameters
from .sweep import PAPER_FREQUENCIES, check_frequency, model_arrays, resolve_variants

__all__ = ["sensitivity", "model_sensitivity", "quantity_sensitivities"]

_R8 = 1.0 / np.sqrt(8.0)
_R38 = np.sqrt(3.0 / 8.0)


def model_sensitivity(model: Model, frequency, *, force: float = 200.0, solution: bool = False):
    """Normalised sensitivities of one model's steady RMS powers to its parameters.

    Parameters
    ----------
    model : Model
        The model (tool mass included).
    frequency : array_like, shape (F,)
        Frequencies [Hz].
    force : float, keyword-only
        F0 [N] (the normalised sensitivities do not depend on it).
    solution : bool, keyword-only
        Also return ``Z`` (F, n) [m] and ``dZ`` (F, n, Np) [m per unit of p] (for
        :func:`quantity_sensitivities`).

    Returns
    -------
    names : tuple of str, length Np
        Parameter names (:meth:`Model.parameters` order).
    values : ndarray, shape (Np,)
        Parameter values.
    power : dict of str to ndarray
        ``"inertia"``, ``"loss"``, ``"elasticity"``: (F, n) RMS power [W].
    dpower : dict of str to ndarray
        The same kinds: (F, n, Np) derivatives dP/dp [W per unit of p].

    Examples
    --------
    One mass: loss ``c w^2 |Z|^2 sqrt(3/8)`` has d ln P / d ln c = 1 + c dln|Z|^2/dc.

    >>> from harmonic import Element, Model, Point
    >>> m = Model("one", "z1", (Point("z1", "m", 1.0),), (Element(("ground", "z1"), 100.0, 2.0),), tool_mass=0.0)
    >>> names, p, P, dP = model_sensitivity(m, [1.0])
    >>> names
    ('z1.mass', 'ground-z1.k', 'ground-z1.c', 'tool_mass')
    >>> w = 2 * np.pi; d = 100.0 - w**2 + 2j * w
    >>> exact = 1.0 - 2.0 * (2.0 * w) ** 2 / abs(d) ** 2     # 1 - 2 (w c)^2 / |d|^2
    >>> bool(np.isclose(dP["loss"][0, 0, 2] * 2.0 / P["loss"][0, 0], exact))
    True
    """
    f = check_frequency(frequency)
    omega = 2.0 * np.pi * f
    m, C, K = model_arrays(model)
    Cd, Kd = diagonals(C, K)
    n, d = model.n, model.drive_index
    B = model.incidence()
    fvec = np.zeros(n)
    fvec[d] = force
    name = model.id or model.name
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):   # checked just below
            Z, power = steady_batch(m[None], C[None], K[None], omega, fvec[None])   # the sweep's kernel
        check_finite(m[None], C[None], K[None], f, fvec[None], {"total": power["total"], "share": power["share"]},
                     name=name)
        Z = Z[0]                                                 # (F, n)
        power = {k: power[k][0] for k in KINDS}
        D = dynamic_stiffness(m, C, K, omega)                    # (F, n, n)
        dZ = _derivative_solve(D, Z, model, omega, n)
    except np.linalg.LinAlgError:
        raise HarmonicError(f"{name!r}: the dynamic stiffness is singular at one of the frequencies (an undamped "
                            "resonance): the response and its sensitivities are not finite") from None
    params = model.parameters()
    names = tuple(params)
    col = {name: i for i, name in enumerate(names)}
    Np = len(names)
    w = omega[:, None]
    da = {kind: np.zeros((n, Np)) for kind in KINDS}             # d(coefficient)/dp without the w factors
    for j, point in enumerate(model.points):
        da["inertia"][j, col[f"{point.id}.mass"]] = 1.0
    da["inertia"][d, col["tool_mass"]] = 1.0
    for r, element in enumerate(model.elements):
        da["elasticity"][:, col[f"{element.name}.k"]] = B[r] ** 2
        da["loss"][:, col[f"{element.name}.c"]] = B[r] ** 2
    Z2 = np.abs(Z) ** 2
    dZ2 = 2.0 * np.real(np.conj(Z)[:, :, None] * dZ)
    scale = {"inertia": w**3 * _R8, "loss": w**2 * _R38, "elasticity": w * _R8}   # (F, 1)
    coef = {"inertia": m, "loss": Cd, "elasticity": Kd}
    dpower = {kind: scale[kind][:, :, None] * (da[kind][None] * Z2[:, :, None] + coef[kind][None, :, None] * dZ2)
              for kind in KINDS}
    if solution:
        return names, np.array([params[k] for k in names]), power, dpower, Z, dZ
    return names, np.array([params[k] for k in names]), power, dpower


#: quantity -> the power of the force amplitude it scales with (a prescribed acceleration sets F0(p)).
_ORDER = {"input_power": 2, "absorbed": 2, "absorbed_segment": 2, "a_hw": 1, "a_rms": 1, "impedance": 0,
          "apparent_mass": 0, "transmissibility": 0}


def quantity_sensitivities(model: Model, names, values, Z, dZ, omega, variables, *, acceleration: bool = False):
    """Normalised sensitivities ``p dQ/dp / Q`` of the biodynamic quantities, from ``Z`` and ``dZ/dp``.

    With ``u = B Z`` the elements' relative displacements (``B`` the incidence), ``Z_d``
    the drive point's and ``p`` the parameter (:func:`model_sensitivity` gives ``dZ/dp``),
    differentiating the closed forms of :func:`harmonic.quantities.sine_quantities`:

    - input power ``-F0 w Im(Z_d) / 2``: ``S = p Im(dZ_d) / Im(Z_d)``;
    - absorbed ``c_e w^2 |u_e|^2 / 2``: ``S = p [delta(p = c_e) / c_e + 2 Re(conj(u_e) du_e) / |u_e|^2]``;
      per segment the sums of ``dP`` over the sums of ``P``;
    - ``a_rms``, ``a_hw`` ``(|Wh|) w^2 |Z_d| / sqrt 2``: ``S = p Re(dZ_d / Z_d)``;
    - impedance ``1 / (i w H_d)``, apparent mass ``-1 / (w^2 H_d)``: the complex
      ``S = -p dZ_d / Z_d``, transmissibility ``Z_j / Z_d``: ``S = p (dZ_j / Z_j - dZ_d / Z_d)``;
      for a complex quantity ``Re S = d ln|Q| / d ln p`` and ``Im S = d arg Q / d ln p`` [rad].

    A prescribed acceleration amplitude makes the force ``F0 = A / (w^2 |Z_d / F0|)`` depend on
    p, ``d ln F0 / d ln p = -p Re(dZ_d / Z_d)``; a quantity proportional to ``F0^k`` (k = 2 for
    the powers, 1 for the accelerations, 0 for the ratios) gains ``k d ln F0 / d ln p``.

    Returns
    -------
    dict of str to ndarray
        ``(F, Np)``, ``(F, e, Np)``, ``(F, segments, Np)`` or ``(F, n, Np)``; complex for the
        impedance, apparent mass and transmissibility.
    """
    from .model import SEGMENTS
    from .quantities import element_segments

    p = np.asarray(values, dtype=float)
    d = model.drive_index
    Zd, dZd = Z[:, d], dZ[:, d, :]
    rel = dZd / Zd[:, None]                                    # d ln Z_d / dp, complex (F, Np)
    dlnF = -p * rel.real if acceleration else 0.0
    out = {}
    for v in variables:
        if v == "input_power":
            s = p * dZd.imag / Zd.imag[:, None]
        elif v in ("absorbed", "absorbed_segment"):
            B = model.incidence().astype(float)
            c = model.dampings
            u, du = Z @ B.T, np.einsum("en,fnp->fep", B, dZ)
            col = {name: i for i, name in enumerate(names)}
            dc = np.zeros((c.size, len(names)))
            for e, element in enumerate(model.elements):
                dc[e, col[f"{element.name}.c"]] = 1.0
            w2 = np.square(omega)[:, None]
            P = 0.5 * c * w2 * np.abs(u) ** 2                               # (F, e)
            dP = 0.5 * w2[..., None] * (dc[None] * np.abs(u[..., None]) ** 2 +
                                        2.0 * c[None, :, None] * np.real(np.conj(u)[..., None] * du))
            if v == "absorbed":
                s = p * dP / P[..., None]
            else:
                segs = element_segments(model)
                s = np.full((omega.size, len(SEGMENTS), len(names)), np.nan)
                for i, name in enumerate(SEGMENTS):
                    mine = [e for e, x in enumerate(segs) if x == name]
                    if mine:
                        s[:, i] = p * dP[:, mine].sum(axis=1) / P[:, mine].sum(axis=1)[:, None]
        elif v in ("a_hw", "a_rms"):
            s = p * rel.real
        elif v in ("impedance", "apparent_mass"):
            s = -p * rel
        elif v == "transmissibility":
            s = p * (dZ / Z[..., None] - rel[:, None, :])
        else:
            raise HarmonicError(f"quantity: no sensitivity of {v!r}")
        k = _ORDER[v]
        if acceleration and k:
            s = s + k * (dlnF[:, None, :] if s.ndim == 3 else dlnF)
        out[v] = s
    return out


def _derivative_solve(D, Z, model: Model, omega, n: int):
    """``dZ/dp = -D^-1 (dD/dp) Z`` for every parameter: (F, n, Np).

    All Np right-hand sides of a frequency share one LU factorisation, so this
    is one batched ``np.linalg.solve`` with Np columns (the elimination kernels
    solve one right-hand side per lane).
    """
    params = model.parameters()
    col = {name: i for i, name in enumerate(params)}
    d, B = model.drive_index, model.incidence()
    w = omega[:, None]
    R = np.zeros((omega.size, n, len(params)), dtype=complex)   # (dD/dp) Z
    for j, point in enumerate(model.points):
        R[:, j, col[f"{point.id}.mass"]] = -(omega**2) * Z[:, j]
    R[:, d, col["tool_mass"]] = -(omega**2) * Z[:, d]
    BZ = Z @ B.T                                                 # (F, e): b_e . Z
    for r, element in enumerate(model.elements):
        R[:, :, col[f"{element.name}.k"]] = B[r] * BZ[:, r, None]
        R[:, :, col[f"{element.name}.c"]] = 1j * w * B[r] * BZ[:, r, None]
    return -np.linalg.solve(D, R)


def sensitivity(variants="all", frequency: Iterable[float] | float = PAPER_FREQUENCIES, *,
                force: float | None = None, tool_mass: float = 6.0, window: float | None = None,
                quantity: str | Sequence[str] = "powers", acceleration: float | None = None,
                excitation=None) -> xr.Dataset:
    """Normalised sensitivities ``d ln Q / d ln p`` of any steady quantity (default: the RMS powers) to every parameter.

    Parameters
    ----------
    variants : "all", str, path, Model or list of them
        As in :func:`harmonic.sweep`.
    frequency : float or sequence of float
        Frequencies [Hz].
    force : float, keyword-only
        F0 [N]; the normalised sensitivities do not depend on it.
    tool_mass : float, keyword-only
        Tool mass [kg] (a parameter too: ``"tool_mass"``).
    window : None, keyword-only
        Only the steady state is differentiated; a window raises HarmonicError.
    quantity : str or list of str, keyword-only
        As in :func:`harmonic.study.study`: ``"powers"`` (default) and any of
        ``"input_power"``, ``"absorbed"``, ``"a_hw"``, ``"a_rms"``, ``"impedance"``,
        ``"apparent_mass"``, ``"transmissibility"`` (:func:`quantity_sensitivities`;
        complex for the complex quantities: real part ``d ln|Q| / d ln p``, imaginary
        part ``d arg Q / d ln p`` [rad]).
    acceleration : float or None, keyword-only
        A prescribed peak drive-point acceleration amplitude [m/s^2] instead of the
        force: the force then depends on the parameters (see :func:`quantity_sensitivities`).
    excitation : Sine or None, keyword-only
        A :class:`~harmonic.excitation.Sine` instead of ``force``/``acceleration`` and
        ``frequency`` (only a sine's steady state is differentiated).

    Returns
    -------
    xarray.Dataset
        dims ``variant``, ``parameter`` (names of :meth:`Model.parameters`; the
        union over the variants, NaN where a variant lacks one), ``frequency``,
        ``point``. Variables ``inertia``, ``loss``, ``elasticity`` and
        ``point_total`` (their sum at the point) (variant, parameter, frequency,
        point) and ``total`` (variant, parameter, frequency), all dimensionless;
        coordinate ``value`` (variant, parameter): the parameter values (SI).

    Examples
    --------
    >>> s = sensitivity("iso10068-z", [16.0])
    >>> s.total.sel(variant="iso10068-z", frequency=16.0).to_series().abs().idxmax()
    'tool_mass'

    Scaling every mass, k and c by l scales D by l, Z by 1/l and every power by
    1/l, so the sensitivities of any power sum to -1 over the parameters:

    >>> float(s.total.sum("parameter").item())
    -1.0

    With the handle's acceleration prescribed, the absorbed power does not depend on the tool mass:

    >>> s = sensitivity("iso10068-z", [16.0], quantity="absorbed", acceleration=10.0)
    >>> abs(float(s.absorbed_segment.sel(parameter="tool_mass").max())) < 1e-12
    True
    """
    from .studyquantities import POWERS, check_quantity, variables_of
    from .sweep import excitation as check_excitation

    quantities = check_quantity(quantity)
    if excitation is not None:
        from .study import sine_only

        frequency, force, acceleration = sine_only(excitation, frequency, force, acceleration,
                                                   who="sensitivity (a sine's steady state is differentiated)")
    force, acceleration = check_excitation(force, acceleration)
    force = 200.0 if force is None else force               # the normalised sensitivities do not depend on it
    if window is not None:
        raise HarmonicError(f"window: sensitivities are computed for the steady state only, got window={window!r}")
    f = check_frequency(frequency)
    models = resolve_variants(variants, tool_mass=tool_mass)
    nmax = max(mod.n for mod in models)
    results = [model_sensitivity(mod, f, force=force, solution=True) for mod in models]
    names = order_parameters(name for r in results for name in r[0])
    V, Np, F = len(models), len(names), f.size
    out = {k: np.full((V, Np, F, nmax), np.nan) for k in (*KINDS, "point_total")}
    total = np.full((V, Np, F), np.nan)
    values = np.full((V, Np), np.nan)
    omega = 2.0 * np.pi * f
    extra = [v for v in variables_of(quantities) if v not in POWERS and v != "force_amplitude"]
    qs = [quantity_sensitivities(mod, r[0], r[1], r[4], r[5], omega, extra, acceleration=acceleration is not None)
          for mod, r in zip(models, results)]
    for v, (own, pvals, power, dpower, Z, dZ) in enumerate(results):
        n = models[v].n
        idx = [names.index(s) for s in own]
        values[v, idx] = pvals
        d = models[v].drive_index
        dlnF = (-pvals * (dZ[:, d, :] / Z[:, d, None]).real if acceleration is not None
                else np.zeros((F, len(own))))             # d ln F0 / d ln p (F, Np_v): 0 for a prescribed force
        with np.errstate(divide="ignore", invalid="ignore"):
            for kind in KINDS:
                out[kind][v][np.ix_(idx, range(F), range(n))] = np.moveaxis(
                    pvals * dpower[kind] / power[kind][:, :, None] + 2.0 * dlnF[:, None, :], -1, 0)
            pp = sum(power[k] for k in KINDS)                    # (F, n)
            dpp = sum(dpower[k] for k in KINDS)                  # (F, n, Np_v)
            out["point_total"][v][np.ix_(idx, range(F), range(n))] = np.moveaxis(
                pvals * dpp / pp[:, :, None] + 2.0 * dlnF[:, None, :], -1, 0)
            total[v, idx] = (pvals * dpp.sum(axis=1) / pp.sum(axis=1)[:, None] + 2.0 * dlnF).T
        if not np.isfinite(total[v, idx]).all():             # no silent NaN: the total power underflowed
            i = int(np.nonzero(~np.isfinite(total[v, idx]).all(axis=0))[0][0])
            raise HarmonicError(f"frequency {float(f[i])!r} Hz: the total power of {models[v].id or models[v].name!r} "
                                "is below the range of double precision; its sensitivities are not defined")
    dims = ("variant", "parameter", "frequency", "point")
    long = {"inertia": "power of inertia", "loss": "power of loss", "elasticity": "power of elasticity",
            "point_total": "total power at the point"}
    data = {}
    if "powers" in quantities:
        data = {k: (dims, out[k], {"long_name": f"Normalised sensitivity d ln P / d ln p of the RMS {long[k]}",
                                   "units": "1"}) for k in out}
        data["total"] = (dims[:-1], total, {"long_name": "Normalised sensitivity d ln P / d ln p of the total RMS "
                                                         "power", "units": "1"})
    coords = {
        "variant": ("variant", [mod.id or mod.name for mod in models], {"long_name": "Model variant"}),
        "parameter": ("parameter", names, {"long_name": "Model parameter"}),
        "frequency": ("frequency", f, {"long_name": "Excitation frequency", "units": "Hz"}),
        "point": ("point", np.arange(1, nmax + 1), {"long_name": "Point of reduction (1-based)"}),
        "value": (("variant", "parameter"), values, {"long_name": "Parameter value (SI: kg, N/m, N s/m)"}),
    }
    if extra:
        data.update(_extra_dataset(models, results, qs, extra, names, f))
    ds = xr.Dataset(data, coords=coords)
    if extra:
        from .responses import responses

        meta = responses(list(models), f[:1], force=1.0)
        ds = ds.assign_coords({c: meta[c] for c in meta.coords if c not in ds.coords and set(meta[c].dims) <=
                               set(ds.dims)})
    from .studyquantities import excitation_attrs

    how = excitation_attrs(force if acceleration is None else None, acceleration)
    ds.attrs = {"kind": "sensitivity", "measure": "steady", "tool_mass": tool_mass, "tool_mass_units": "kg",
                **how, "quantities": ", ".join(quantities), "harmonic_version": __version__,
                "method": "direct differentiation dZ/dp = -D^-1 (dD/dp) Z of the steady solve"}
    return ds


def _extra_dataset(models, results, qs, extra, names, f) -> dict:
    """The sensitivities of the quantities other than the powers, padded over the variants: name -> (dims, array, attrs)."""
    from .model import SEGMENTS
    from .responses import _VARS
    from .studyquantities import CORE, RESPOND_ATTRS

    V, Np, F = len(models), len(names), f.size
    width = {"point": max(m.n for m in models), "element": max(len(m.elements) for m in models),
             "segment": len(SEGMENTS)}
    data = {}
    for var in extra:
        core = CORE[var]
        arr = np.full((V, Np, F, *((width[core],) if core else ())),
                      np.nan + 0j if np.iscomplexobj(qs[0][var]) else np.nan,
                      dtype=complex if np.iscomplexobj(qs[0][var]) else float)
        for v, (r, q) in enumerate(zip(results, qs)):
            idx = [names.index(s) for s in r[0]]
            x = np.moveaxis(q[var], -1, 0)                   # (Np_v, F, *core)
            arr[(v, idx, slice(None), *((slice(0, x.shape[-1]),) if core else ()))] = x
        long = (RESPOND_ATTRS[var] if var in RESPOND_ATTRS else {"long_name": _VARS[var][1]})["long_name"]
        what = (" (complex: real part d ln|Q| / d ln p, imaginary part d arg Q / d ln p in rad)"
                if arr.dtype == complex else "")
        data[var] = (("variant", "parameter", "frequency", *((core,) if core else ())), arr,
                     {"long_name": f"Normalised sensitivity d ln Q / d ln p of: {long}{what}", "units": "1"})
    return data
