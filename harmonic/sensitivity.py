"""Analytic sensitivities of the steady-state RMS powers to every model parameter.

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

from collections.abc import Iterable

import numpy as np
import xarray as xr

from ._version import __version__
from .assemble import diagonals
from .contract import force_description
from .errors import HarmonicError
from .model import Model
from .engine.products import KINDS
from .engine.steady import check_finite, dynamic_stiffness, steady_batch
from .study import order_parameters
from .sweep import PAPER_FREQUENCIES, check_frequency, model_arrays, resolve_variants

__all__ = ["sensitivity", "model_sensitivity"]

_R8 = 1.0 / np.sqrt(8.0)
_R38 = np.sqrt(3.0 / 8.0)


def model_sensitivity(model: Model, frequency, *, force: float = 200.0):
    """Normalised sensitivities of one model's steady RMS powers to its parameters.

    Parameters
    ----------
    model : Model
        The model (tool mass included).
    frequency : array_like, shape (F,)
        Frequencies [Hz].
    force : float, keyword-only
        F0 [N] (the normalised sensitivities do not depend on it).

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
    return names, np.array([params[k] for k in names]), power, dpower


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
                force: float = 200.0, tool_mass: float = 6.0, window: float | None = None) -> xr.Dataset:
    """Normalised sensitivities ``d ln P / d ln p`` of the steady RMS powers to every parameter.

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
    """
    if window is not None:
        raise HarmonicError(f"window: sensitivities are computed for the steady state only, got window={window!r}")
    f = check_frequency(frequency)
    models = resolve_variants(variants, tool_mass=tool_mass)
    nmax = max(mod.n for mod in models)
    results = [model_sensitivity(mod, f, force=force) for mod in models]
    names = order_parameters(name for r in results for name in r[0])
    V, Np, F = len(models), len(names), f.size
    out = {k: np.full((V, Np, F, nmax), np.nan) for k in (*KINDS, "point_total")}
    total = np.full((V, Np, F), np.nan)
    values = np.full((V, Np), np.nan)
    for v, (own, pvals, power, dpower) in enumerate(results):
        n = models[v].n
        idx = [names.index(s) for s in own]
        values[v, idx] = pvals
        with np.errstate(divide="ignore", invalid="ignore"):
            for kind in KINDS:
                out[kind][v][np.ix_(idx, range(F), range(n))] = np.moveaxis(
                    pvals * dpower[kind] / power[kind][:, :, None], -1, 0)
            pp = sum(power[k] for k in KINDS)                    # (F, n)
            dpp = sum(dpower[k] for k in KINDS)                  # (F, n, Np_v)
            out["point_total"][v][np.ix_(idx, range(F), range(n))] = np.moveaxis(
                pvals * dpp / pp[:, :, None], -1, 0)
            total[v, idx] = (pvals * dpp.sum(axis=1) / pp.sum(axis=1)[:, None]).T
        if not np.isfinite(total[v, idx]).all():             # no silent NaN: the total power underflowed
            i = int(np.nonzero(~np.isfinite(total[v, idx]).all(axis=0))[0][0])
            raise HarmonicError(f"frequency {float(f[i])!r} Hz: the total power of {models[v].id or models[v].name!r} "
                                "is below the range of double precision; its sensitivities are not defined")
    dims = ("variant", "parameter", "frequency", "point")
    long = {"inertia": "power of inertia", "loss": "power of loss", "elasticity": "power of elasticity",
            "point_total": "total power at the point"}
    data = {k: (dims, out[k], {"long_name": f"Normalised sensitivity d ln P / d ln p of the RMS {long[k]}",
                               "units": "1"}) for k in out}
    data["total"] = (dims[:-1], total, {"long_name": "Normalised sensitivity d ln P / d ln p of the total RMS power",
                                        "units": "1"})
    return xr.Dataset(
        data,
        coords={
            "variant": ("variant", [mod.id or mod.name for mod in models], {"long_name": "Model variant"}),
            "parameter": ("parameter", names, {"long_name": "Model parameter"}),
            "frequency": ("frequency", f, {"long_name": "Excitation frequency", "units": "Hz"}),
            "point": ("point", np.arange(1, nmax + 1), {"long_name": "Point of reduction (1-based)"}),
            "value": (("variant", "parameter"), values, {"long_name": "Parameter value (SI: kg, N/m, N s/m)"}),
        },
        attrs={"kind": "sensitivity", "measure": "steady", "tool_mass": tool_mass, "tool_mass_units": "kg",
               "force_amplitude": force, "force_amplitude_units": "N", "excitation": "force",
               "excitation_description": force_description(force), "harmonic_version": __version__,
               "method": "direct differentiation dZ/dp = -D^-1 (dD/dp) Z of the steady solve"},
    )
