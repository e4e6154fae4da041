"""Cross-check of the closed-form power flows against the time-domain simulation.

:func:`validation.simulate` with ``flows=True`` integrates, from its own time
series, the input power ``F z'_d`` and the power dissipated in every element's
damper ``c_e (z'_a - z'_b)^2``; :func:`flows_crosscheck` compares

- their means over the late window (whole periods after settling) with
  :func:`harmonic.responses.responses` (``input_power``, ``absorbed``: the
  time means ``-F0 w Im(Z_d) / 2`` and ``c_e w^2 |Z_a - Z_b|^2 / 2``), as ``numeric / closed - 1``;
- over the window from rest ``[0, T]``, the simulation's own energy balance,
  ``T (mean input - sum mean absorbed)`` against the energy ``E(T)`` stored at
  ``T`` (relative to ``T`` times the mean input), a check of the time series that
  needs no closed form.

Cases: catalog models and seeded random networks (:func:`random_networks`).
:data:`QUICK` (the test suite's, short runs) and :data:`FULL` (the report's).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from harmonic import Element, Model, Point
from harmonic.responses import responses

from .crosscheck import relative_difference
from .simulate import simulate

__all__ = ["flows_crosscheck", "random_networks", "QUICK", "FULL", "TOLERANCE"]

#: Largest relative difference allowed (tight settings) for the input and absorbed powers and the energy balance.
TOLERANCE = 1e-6

#: Powers of an element below this fraction of its case's input are compared as 0 (both are round-off).
NEGLIGIBLE = 1e-12


def random_networks(count: int, *, seed: int = 2015, max_points: int = 4, sigma_min: float = 8.0) -> list[Model]:
    """``count`` seeded random grounded networks (chains to the ground plus cross links), ids ``random-<i>``.

    Masses 0.05..5 kg, stiffnesses 1e3..1e5 N/m, dampers 20..400 N s/m, a random
    drive point and tool mass 0..2 kg; drawn again until the slowest free mode
    decays at ``sigma >= sigma_min`` [1/s] (so that short runs settle).

    Examples
    --------
    >>> [m.n for m in random_networks(3)]
    [4, 3, 2]
    """
    from .simulate import _cases

    rng = np.random.default_rng(seed)
    out: list[Model] = []
    while len(out) < count:
        n = int(rng.integers(1, max_points + 1))
        ids = [f"p{i + 1}" for i in range(n)]
        points = tuple(Point(pid, f"point {pid}", float(10 ** rng.uniform(np.log10(0.05), np.log10(5.0))))
                       for pid in ids)
        pairs, elements = set(), []
        def link(a, b):
            if a != b and frozenset((a, b)) not in pairs:
                pairs.add(frozenset((a, b)))
                elements.append(Element((a, b), k=float(10 ** rng.uniform(3, 5)),
                                        c=float(10 ** rng.uniform(np.log10(20), np.log10(400)))))
        for i, pid in enumerate(ids):
            link(str(rng.choice(["ground", *ids[:i]])), pid)
        for _ in range(int(rng.integers(0, n + 1))):
            link(str(rng.choice(["ground", *ids])), str(rng.choice(ids)))
        model = Model(name=f"random network {len(out) + 1}", id=f"random-{len(out) + 1}",
                      drive=str(rng.choice(ids)), points=points, elements=tuple(elements),
                      tool_mass=float(rng.uniform(0.0, 2.0)))
        if _cases(model, np.array([10.0]), 1.0)[0].sigma >= sigma_min:
            out.append(model)
    return out


#: The test suite's check, 5 cases: Dong V2 at 16 Hz over 4 s (its slowest mode decays by exp(-30) in 3.3 s),
#: ISO 10068 y at 16 Hz over 9 s (7.7 s), 3 random networks at 25 Hz over 4 s (<= 3.75 s).
QUICK = ({"variants": ("dong2007-v2",), "frequency": (16.0,), "duration": 4.0},
         {"variants": ("iso10068-y",), "frequency": (16.0,), "duration": 9.0},
         {"variants": "random:3", "frequency": (25.0,), "duration": 4.0})

#: The report's: the paper's five systems at 16, 30, 60, 90 Hz over 40 s, and 5 random networks at 3 frequencies.
FULL = ({"variants": "all", "frequency": (16.0, 30.0, 60.0, 90.0), "duration": 40.0},
        {"variants": "random:5", "frequency": (8.0, 40.0, 150.0), "duration": 12.0})


def _variants(spec):
    if isinstance(spec, str) and spec.startswith("random:"):
        return random_networks(int(spec.split(":", 1)[1]))
    return spec


def _one(variants, frequency, duration: float, *, force: float, settings) -> xr.Dataset:
    """Differences of one group of cases (variant, frequency[, element]); each model keeps its own tool mass."""
    models = _variants(variants)
    if not isinstance(models, (str, Model)) and models and isinstance(models[0], Model):
        parts = [_one_model(m, frequency, duration, force=force, settings=settings) for m in models]
        return xr.concat(parts, dim="variant", join="outer")
    return _one_model(models, frequency, duration, force=force, settings=settings, tool_mass=6.0)


def _one_model(model, frequency, duration, *, force, settings, tool_mass=None) -> xr.Dataset:
    tool = model.tool_mass if isinstance(model, Model) else tool_mass
    num = simulate(model, frequency, duration, force=force, tool_mass=tool, settings=settings, flows=True)
    ref = responses(model, frequency, force=force, tool_mass=tool)
    floor = NEGLIGIBLE * ref.input_power.values[..., None]
    absorbed = relative_difference(num.absorbed_late.values, ref.absorbed.values[..., :num.sizes["element"]],
                                   floor=floor)
    T = duration
    balance = (T * (num.input_power_mean - num.absorbed_mean.sum("element")) - num.stored_energy) / (
        T * num.input_power_mean)
    pair = ("variant", "frequency")
    coords = {"variant": num.variant.values, "frequency": num.frequency.values}
    return xr.Dataset({
        "input_power": (pair, relative_difference(num.input_power_late.values, ref.input_power.values),
                        {"long_name": "Input power, late-window mean (numeric) / closed form - 1", "units": "1"}),
        "absorbed": (("variant", "frequency", "element"), absorbed,
                     {"long_name": "Absorbed power per element, late-window mean (numeric) / closed form - 1",
                      "units": "1"}),
        "energy_balance": (pair, balance.values,
                           {"long_name": "(T (mean input - sum mean absorbed) - E(T)) / (T mean input), numeric, "
                                         "from rest", "units": "1"}),
        "input_power_closed": (pair, ref.input_power.values, {"long_name": "Input power, closed form", "units": "W"}),
        "transient_left": (pair, num.transient_left.values,
                           {"long_name": "Decay factor of the slowest mode at the late start", "units": "1"}),
        "wall_time": (pair, num.wall_time.values, {"long_name": "Simulation wall time per case", "units": "s"}),
    }, coords={**coords, "element": num.element.values})


def flows_crosscheck(groups: Sequence[dict] = QUICK, *, force: float = 200.0, settings="tight") -> xr.Dataset:
    """Compare the simulated input and absorbed powers with the closed forms; the energy balance from rest.

    Parameters
    ----------
    groups : sequence of dict
        Each ``{"variants": ..., "frequency": ..., "duration": T}``; ``variants`` as
        for :func:`harmonic.sweep` (catalog models get the 6 kg tool) or
        ``"random:n"`` for :func:`random_networks` (their own tool masses).
    force : float, keyword-only
        Force amplitude [N].
    settings : keyword-only
        Solver settings of :func:`validation.simulate` (default ``"tight"``).

    Returns
    -------
    xarray.Dataset
        ``input_power``, ``energy_balance`` (variant, frequency), ``absorbed``
        (variant, frequency, element): signed relative differences; ``worst``
        (attr): the largest ``|difference|`` of all; NaN for the padding.

    Examples
    --------
    >>> r = flows_crosscheck(({"variants": "random:1", "frequency": (25.0,), "duration": 3.0},))
    >>> bool(r.attrs["worst"] < TOLERANCE)
    True
    """
    parts = [_one(g["variants"], g["frequency"], g["duration"], force=force, settings=settings) for g in groups]
    out = xr.concat(parts, dim="variant", join="outer") if len(parts) > 1 else parts[0]
    worst = max(float(np.nanmax(np.abs(out[k].values))) for k in ("input_power", "absorbed", "energy_balance"))
    out.attrs = {"worst": worst, "tolerance": TOLERANCE, "cases": int(out.input_power.notnull().sum()),
                 "force_amplitude": force}
    return out
