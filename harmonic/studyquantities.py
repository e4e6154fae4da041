"""Studies over every biodynamic quantity: the batched kernel behind ``study(..., quantity=...)``.

:func:`harmonic.study` (and :func:`harmonic.montecarlo`, :func:`harmonic.sensitivity`)
offer, besides the paper's RMS powers (``quantity="powers"``, the default), every
quantity of :func:`harmonic.responses` and :func:`harmonic.respond`, under the same
names, long names and units:

========================  ==========================================  ==========================
quantity                  variables                                   trailing dim
========================  ==========================================  ==========================
``"powers"``              ``inertia``, ``loss``, ``elasticity``,      ``point`` (``total``: none)
                          ``share``, ``displacement``, ``total``
``"input_power"``         ``input_power`` [W]                         none
``"absorbed"``            ``absorbed`` [W], ``absorbed_segment`` [W]  ``element``, ``segment``
``"a_hw"``, ``"a_rms"``   ``a_hw``, ``a_rms`` [m/s^2] (rms)           none
``"impedance"``           ``impedance`` [N s/m], complex              none
``"apparent_mass"``       ``apparent_mass`` [kg], complex             none
``"transmissibility"``    ``transmissibility`` [1], complex           ``point``
========================  ==========================================  ==========================

A sine (a force ``F0`` or a prescribed drive-point acceleration amplitude ``A``, both
peak values) is solved for all parameter sets of a variant at once: the batch of
unit-force responses ``H`` (G, F, n) comes from the sweep's kernel
(:func:`harmonic.engine.steady.steady_batch`, chosen by its cost model), and
:func:`harmonic.quantities.sine_quantities` turns it into every quantity
(``F0 = A / |w^2 H_d|`` for an acceleration; the powers scale with ``F0^2``). The
formulas are those of :func:`harmonic.responses` (:doc:`/guide/biodynamics`); ``a_hw``
of a sine is ``|Wh(f)| w^2 |Z_d| / sqrt 2`` as in :func:`harmonic.respond`.
"""

from __future__ import annotations

import numpy as np

from .assemble import assemble
from .engine.steady import engine_for, steady_batch
from .errors import HarmonicError
from .model import SEGMENTS, Model
from .quantities import element_segments, force_for_acceleration, sine_quantities

__all__ = ["QUANTITIES", "POWERS", "check_quantity", "variables_of", "quantity_kernel", "CORE", "COMPLEX", "RESPOND_ATTRS", "excitation_attrs", "assemble_sets",
           "RESPOND_QUANTITIES"]

#: The paper's powers: the default quantity of every study.
POWERS = ("inertia", "loss", "elasticity", "share", "displacement", "total")

#: quantity -> the variables it adds to a study.
QUANTITIES = {
    "powers": POWERS,
    "input_power": ("input_power",),
    "absorbed": ("absorbed", "absorbed_segment"),
    "a_hw": ("a_hw",),
    "a_rms": ("a_rms",),
    "impedance": ("impedance",),
    "apparent_mass": ("apparent_mass",),
    "transmissibility": ("transmissibility",),
}

#: The quantities that :func:`harmonic.respond` defines for every excitation (the frequency functions
#: impedance, apparent mass and transmissibility are those of a sine).
RESPOND_QUANTITIES = ("powers", "input_power", "absorbed", "a_hw", "a_rms")

#: variable -> its trailing dim (None: a value per parameter set and frequency).
CORE = {"inertia": "point", "loss": "point", "elasticity": "point", "share": "point", "displacement": "point",
        "total": None, "input_power": None, "absorbed": "element", "absorbed_segment": "segment", "a_hw": None,
        "a_rms": None, "impedance": None, "apparent_mass": None, "transmissibility": "point",
        "force_amplitude": None}

#: The complex variables.
COMPLEX = ("displacement", "impedance", "apparent_mass", "transmissibility")


def check_quantity(quantity) -> tuple[str, ...]:
    """The quantities asked for, checked: a name of :data:`QUANTITIES` or a list of them (order kept).

    Examples
    --------
    >>> check_quantity(["absorbed", "a_hw", "absorbed"])
    ('absorbed', 'a_hw')
    >>> check_quantity("power")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: quantity: unknown 'power'; known: powers, input_power, absorbed, a_hw, a_rms, impedance, apparent_mass, transmissibility
    """
    names = [quantity] if isinstance(quantity, str) else list(quantity) if quantity is not None else []
    if not names:
        raise HarmonicError(f"quantity: give a name or a non-empty list, got {quantity!r}")
    for q in names:
        if q not in QUANTITIES:
            raise HarmonicError(f"quantity: unknown {q!r}; known: {', '.join(QUANTITIES)}")
    return tuple(dict.fromkeys(names))


def variables_of(quantities) -> tuple[str, ...]:
    """The variables of the quantities, with ``force_amplitude`` [N] (always, as in :func:`harmonic.responses`).

    Examples
    --------
    >>> variables_of(("a_hw", "input_power"))
    ('a_hw', 'input_power', 'force_amplitude')
    """
    return (*dict.fromkeys(v for q in quantities for v in QUANTITIES[q]), "force_amplitude")


def assemble_sets(model: Model, names, force: float, flat, *, dampings: bool = False):
    """``m (G, n), C, K (G, n, n), f0 (G,)`` of G parameter sets (the given names varied, the rest the model's).

    ``dampings=True`` appends the element dampings ``c (G, e)``.
    """
    base = {**model.parameters(), "force": force}
    given = dict(zip(names, flat))
    G = flat[0].size if flat else 1

    def column(keys):
        return np.stack([np.broadcast_to(given.get(key, base[key]), (G,)) for key in keys], axis=-1)

    masses = column([f"{p.id}.mass" for p in model.points])
    k = column([f"{e.name}.k" for e in model.elements])
    c = column([f"{e.name}.c" for e in model.elements])
    tool = np.broadcast_to(given.get("tool_mass", base["tool_mass"]), (G,))
    f0 = np.broadcast_to(given.get("force", base["force"]), (G,))
    m, C, K = assemble(masses, k, c, model.incidence(), drive=model.drive_index, tool_mass=tool)
    if dampings:
        return m, C, K, np.asarray(f0, dtype=float), c
    return m, C, K, np.asarray(f0, dtype=float)


def quantity_kernel(*args, model: Model, names: tuple[str, ...], force: float, acceleration: float | None,
                    variables: tuple[str, ...], sizes: dict, absent: int = 0, progress=None, out: dict | None = None,
                    block_bytes: int = 1 << 25, engine: str | None = None):
    """The study's variables of one model over a batch of parameter sets, under a sine: a tuple of arrays.

    ``args`` are the varied parameter values (in the order of ``names``), then ``absent``
    arrays of parameters the model lacks, then the frequency [Hz] (last axis); they
    broadcast as :func:`xarray.apply_ufunc` passes them. The G parameter sets are
    assembled (eq. 3.1, 3.2) and solved for a unit force on the drive point by
    :func:`harmonic.engine.steady.steady_batch` in blocks of about ``block_bytes``;
    :func:`harmonic.quantities.sine_quantities` gives every quantity at the force
    amplitude ``force`` [N] or, with ``acceleration`` A [m/s^2], ``F0 = A / |w^2 H_d|``.
    ``sizes``: the padded trailing sizes ``{"point": ..., "element": ..., "segment": ...}``
    (NaN where the model has fewer; everything NaN with ``absent > 0``). ``out``: arrays
    ``(G, F, *core)`` to fill; ``progress(k)`` after each block; ``engine``: the steady
    kernel of every block (default: chosen once for the whole batch, so all blocks are alike).

    Returns one array per name of ``variables``, shape ``(..., F, *core)``.
    """
    arrays = [np.asarray(a, dtype=float) for a in args]
    shape = np.broadcast_shapes(*(a.shape for a in arrays)) or (1,)
    arrays = [a.reshape(a.shape or (1,)) for a in arrays]
    pshape, F = shape[:-1], shape[-1]
    G = int(np.prod(pshape, dtype=np.int64))

    def core(v):
        return () if CORE[v] is None else (sizes[CORE[v]],)

    if out is None:
        out = {v: np.empty((G, F, *core(v)), dtype=complex if v in COMPLEX else float) for v in variables}
    for v in variables:
        out[v][...] = np.nan
    n, e = model.n, len(model.elements)
    if not absent and G and F:
        values, frequency = arrays[:len(names)], arrays[-1].reshape(-1)
        flat = [np.broadcast_to(v, shape)[..., 0].reshape(G) for v in values]
        m, C, K, f0, c = assemble_sets(model, names, force, flat, dampings=True)
        omega = 2.0 * np.pi * frequency
        d = model.drive_index
        unit = np.zeros((1, n))
        unit[0, d] = 1.0
        engine = engine or engine_for(m, C, K, omega, np.broadcast_to(unit, (G, n)))
        segs, inc = element_segments(model), model.incidence()
        step = max(1, block_bytes // max(1, F * n * 112))
        for lo in range(0, G, step):
            g = slice(lo, min(G, lo + step))
            _block(model, m[g], C[g], K[g], f0[g], c[g], omega, frequency, acceleration, segs, inc, engine,
                   {v: out[v][g] for v in variables}, n, e)
            if progress is not None:
                progress((g.stop - lo) * F)
    return tuple(out[v].reshape(pshape + out[v].shape[1:]) for v in variables)


def _block(model, m, C, K, f0, c, omega, frequency, acceleration, segs, inc, engine, out, n, e) -> None:
    """One block of parameter sets into ``out`` (arrays (g, F, *core), padded); one-line errors."""
    g, d = m.shape[0], model.drive_index
    unit = np.zeros((g, n))
    unit[:, d] = 1.0
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):     # checked just below
            H, p = steady_batch(m, C, K, omega, unit, engine=engine)
            Hd = H[..., d]
            F0 = f0[:, None] if acceleration is None else force_for_acceleration(Hd, omega, acceleration)
            q = sine_quantities(H, omega, F0, c, inc, d, segments=segs, names=SEGMENTS, frequency=frequency,
                                want=out.keys())
            if "total" in out:
                scale = np.square(np.broadcast_to(F0, Hd.shape))
                for k in ("inertia", "loss", "elasticity"):
                    if k in out:
                        q[k] = p[k] * scale[..., None]
                q["total"], q["share"] = p["total"] * scale, p["share"]
    except np.linalg.LinAlgError:
        raise HarmonicError(f"{model.id or model.name!r}: the dynamic stiffness is singular at one of the "
                            "frequencies (an undamped resonance): the response is not finite") from None
    bad = ~(np.isfinite(H).all(axis=-1) & (Hd != 0) & np.isfinite(p["total"]) &
            np.isfinite(np.broadcast_to(F0, Hd.shape) ** 2))
    if bad.any():
        i = np.argwhere(bad)[0]
        raise HarmonicError(f"frequency {float(frequency[i[1]])!r} Hz: the response of {model.id or model.name!r} "
                            "is not finite (an undamped resonance, or a force, mass or frequency beyond double "
                            "precision)")
    width = {"point": n, "element": e, "segment": len(SEGMENTS)}
    for v, arr in out.items():
        x = q[v]
        if CORE[v] is None:
            arr[...] = x
        else:
            arr[..., :width[CORE[v]]] = x


#: The attrs of the variables that :func:`harmonic.respond` defines (and :func:`harmonic.responses` does not).
RESPOND_ATTRS = {
    "a_rms": {"long_name": "RMS acceleration of the drive point (unweighted)", "units": "m/s^2"},
    "a_hw": {"long_name": "Wh-weighted RMS acceleration of the drive point (ISO 5349-1)", "units": "m/s^2"},
}


def excitation_attrs(force: float | None, acceleration: float | None) -> dict:
    """The excitation attrs of the data contract for a sine force F0 [N] or a prescribed acceleration A [m/s^2].

    Examples
    --------
    >>> excitation_attrs(None, 9.81)["excitation"]
    'acceleration'
    """
    from .contract import acceleration_description, force_description

    if acceleration is None:
        return {"excitation": "force", "force_amplitude": force, "force_amplitude_units": "N",
                "excitation_description": force_description(force)}
    return {"excitation": "acceleration", "acceleration": float(acceleration), "acceleration_units": "m/s^2",
            "excitation_description": acceleration_description(float(acceleration))}
