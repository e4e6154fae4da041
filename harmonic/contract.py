"""The data contract of every harmonic result: one name for one thing.

Every Dataset harmonic returns or writes (:func:`harmonic.sweep`,
:func:`harmonic.responses`, :func:`harmonic.respond`, the studies, and any new
result kind) uses these names, so that results select, merge and plot alike.

Dimensions (:data:`DIMS`), each with an index coordinate of the same name:

- ``variant``: the model variant (its catalog id, or the model's name);
- ``frequency`` [Hz]: the excitation frequency (respond: the common fundamental);
- ``point``: the point of reduction, 1-based; ``element``: the model's
  element, 1-based in model-file order;
- ``segment``: the body segment, labelled by its name
  (:data:`harmonic.model.SEGMENTS`), so ``ds.absorbed_segment.sel(segment="hand-tool")``
  works on every result that has it;
- ``axis``: the measurement axis, labelled ``x``, ``y``, ``z``;
- ``excitation``: the excitation, labelled by its description.

Coordinates that describe a point or an element carry that prefix and that
dimension (:data:`COORDS`): ``point_name``, ``point_id``, ``point_segment`` (the
body segment a point lies in) over (variant, point); ``element_id``,
``element_between``, ``element_segment`` over (variant, element); ``model_name``
and ``drive_point`` over variant. A name of a dimension is never used for
anything but that dimension's labels.

Global attrs (:data:`ATTRS`), in every result: ``kind`` (:data:`KINDS`),
``tool_mass`` with ``tool_mass_units = "kg"`` (a list, one per variant, where
they differ; absent only where the tool mass is itself varied over a dimension),
``excitation_description`` (what drives the drive point, in words, with peak or
rms said) and ``harmonic_version``. Every data variable has ``long_name`` and
``units``.

:func:`check` asserts the contract on a Dataset; :func:`upgrade` renames a file
written before the contract (``harmonic.io.read`` applies it).

Examples
--------
>>> import harmonic
>>> ds = harmonic.responses("iso10068-z", [16.0])
>>> check(ds)
>>> float(ds.absorbed_segment.sel(segment="hand-tool", frequency=16.0).squeeze()) > 0
True
"""

from __future__ import annotations

from .errors import HarmonicError
from .model import SEGMENTS

__all__ = ["DIMS", "COORDS", "ATTRS", "KINDS", "AXES", "check", "upgrade", "force_description",
           "acceleration_description"]

#: The shared dimensions: name -> what it indexes. Each has an index coordinate of that name.
DIMS = {
    "variant": "model variant (catalog id or model name)",
    "frequency": "excitation frequency [Hz]",
    "point": "point of reduction, 1-based",
    "element": "element, 1-based in model-file order",
    "segment": "body segment, labelled by name (harmonic.model.SEGMENTS)",
    "axis": "measurement axis, labelled x, y, z",
    "excitation": "excitation, labelled by its description",
}

#: The shared non-index coordinates: name -> the dimensions it must have.
COORDS = {
    "point_name": ("variant", "point"),
    "point_id": ("variant", "point"),
    "point_segment": ("variant", "point"),
    "element_id": ("variant", "element"),
    "element_between": ("variant", "element"),
    "element_segment": ("variant", "element"),
    "model_name": ("variant",),
    "drive_point": ("variant",),
}

#: The global attrs every result has.
ATTRS = ("kind", "tool_mass", "tool_mass_units", "excitation_description", "harmonic_version")

#: The result kinds (``attrs["kind"]``).
KINDS = ("sweep", "responses", "respond", "study", "montecarlo", "sensitivity", "compare", "exposure", "fit")

#: The labels of the ``axis`` dimension.
AXES = ("x", "y", "z")

#: Names written before the contract: old coordinate -> new (see :func:`upgrade`).
_OLD = {"segment_name": "segment"}


def check(ds, *, name: str = "the result") -> None:
    """Raise a one-line :class:`HarmonicError` unless ``ds`` follows the data contract (see the module docstring).

    Examples
    --------
    >>> import harmonic
    >>> check(harmonic.sweep("iso10068-z", [16.0]))
    >>> check(harmonic.sweep("iso10068-z", [16.0]).rename_vars(point_segment="segment"))
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: the result: 'segment' must be the index of the segment dimension, not a coordinate over (variant, point)
    """
    import xarray as xr

    if not isinstance(ds, xr.Dataset):
        raise HarmonicError(f"{name} is not an xarray.Dataset, got {type(ds).__name__}")
    for dim in DIMS:
        if dim in ds.variables and tuple(ds[dim].dims) != (dim,):
            raise HarmonicError(f"{name}: {dim!r} must be the index of the {dim} dimension, not a coordinate over "
                                f"({', '.join(map(str, ds[dim].dims))})")
        if dim in ds.dims and dim not in ds.indexes:
            raise HarmonicError(f"{name}: the {dim} dimension has no labels (no {dim!r} coordinate)")
    for old in _OLD:
        if old in ds.variables:
            raise HarmonicError(f"{name}: {old!r} is an old name: read the file with harmonic.io.read to upgrade it")
    if "segment" in ds.dims and not set(map(str, ds.segment.values)) <= set(SEGMENTS):
        raise HarmonicError(f"{name}: segment labels must be among {', '.join(SEGMENTS)}")
    if "axis" in ds.dims and not set(map(str, ds.axis.values)) <= set(AXES):
        raise HarmonicError(f"{name}: axis labels must be among {', '.join(AXES)}")
    if "frequency" in ds.variables and str(ds.frequency.attrs.get("units")) != "Hz":
        raise HarmonicError(f"{name}: the frequency has units {ds.frequency.attrs.get('units')!r}, expected 'Hz'")
    for coord, dims in COORDS.items():
        if coord in ds.variables and not set(dims) & {"point", "element"} <= set(map(str, ds[coord].dims)):
            raise HarmonicError(f"{name}: {coord!r} must be over ({', '.join(dims)}), got "
                                f"({', '.join(map(str, ds[coord].dims))})")
    for attr in ATTRS:
        if attr not in ds.attrs and not (attr.startswith("tool_mass") and "tool_mass" in ds.dims):
            raise HarmonicError(f"{name}: the attr {attr!r} is missing")
    if "tool_mass" in ds.attrs and ds.attrs.get("tool_mass_units") != "kg":
        raise HarmonicError(f"{name}: tool_mass_units must be 'kg', got {ds.attrs.get('tool_mass_units')!r}")
    if ds.attrs.get("kind") not in KINDS:
        raise HarmonicError(f"{name}: kind {ds.attrs.get('kind')!r} is not one of {', '.join(KINDS)}")
    for var, v in ds.data_vars.items():
        for key in ("long_name", "units"):
            if key not in v.attrs:
                raise HarmonicError(f"{name}: variable {var!r} has no {key!r}")


def force_description(force: float) -> str:
    """The ``excitation_description`` attr of a sine force of peak amplitude ``force`` [N].

    Examples
    --------
    >>> force_description(200.0)
    'sine force of amplitude 200 N (peak) on the drive point'
    """
    return f"sine force of amplitude {force:g} N (peak) on the drive point"


def acceleration_description(acceleration: float) -> str:
    """The ``excitation_description`` attr of a prescribed drive-point acceleration of peak amplitude [m/s^2].

    Examples
    --------
    >>> acceleration_description(10.0)
    'prescribed drive-point sine acceleration of amplitude 10 m/s^2 (peak): force amplitude A / |w^2 H_d| per frequency'
    """
    return (f"prescribed drive-point sine acceleration of amplitude {acceleration:g} m/s^2 (peak): "
            "force amplitude A / |w^2 H_d| per frequency")


def _describe_force(attrs) -> str:
    if attrs.get("excitation") == "acceleration" and "acceleration" in attrs:
        return acceleration_description(float(attrs["acceleration"]))
    if "force_amplitude" in attrs:
        return force_description(float(attrs["force_amplitude"]))
    return "unknown (file written before harmonic recorded it)"


def upgrade(ds):
    """The Dataset with the contract's names, for a result written before the contract; others are returned as is.

    Old names: the point's segment was the coordinate ``segment`` over
    (variant, point) (sweeps, respond), now ``point_segment``; the respond
    segment dimension's labels were ``segment_name``, now the index ``segment``.
    A sweep had no ``kind`` attr; ``excitation_description`` is added from the
    force or acceleration attrs (sweep, responses) or the excitation labels (respond).

    Examples
    --------
    >>> import harmonic
    >>> old = harmonic.sweep("iso10068-z", [16.0]).rename_vars(point_segment="segment")
    >>> check(upgrade(old))
    """
    if "segment" in ds.variables and tuple(ds["segment"].dims) != ("segment",):
        ds = ds.rename_vars({"segment": "point_segment"})
    if "segment_name" in ds.variables:
        ds = ds.assign_coords(segment=("segment", [str(s) for s in ds["segment_name"].values],
                                       dict(ds["segment_name"].attrs, long_name="Body segment")))
        ds = ds.drop_vars("segment_name")
    if "kind" not in ds.attrs and {"inertia", "total", "share"} <= set(ds.data_vars):
        ds.attrs["kind"] = "study" if set(ds.dims) - {"variant", "frequency", "point", "complex"} else "sweep"
    if "excitation_description" not in ds.attrs:
        if ds.attrs.get("kind") == "respond" and "excitation" in ds.dims:
            ds.attrs["excitation_description"] = "; ".join(map(str, ds.excitation.values))
        else:
            ds.attrs["excitation_description"] = _describe_force(ds.attrs)
    return ds
