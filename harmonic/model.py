"""Lumped mass-spring-damper models of the hand-arm system with a tool.

A model is a set of *points of reduction* (each with a mass) joined to each other
and to the ground by *elements*: a spring ``k`` [N/m] and a viscous damper ``c``
[N s/m] in parallel (paper section 3, Fig. 2). The tool mass ``mN`` is lumped on
the *drive* point, where the harmonic force acts.

The equations of motion are ``M z'' + C z' + K z = F(t)`` (eq. 3.1, 3.2), with

- ``M = diag(m_1, ..., m_n) + mN e_d e_d^T`` (the tool mass on the drive point d),
- ``K = B^T diag(k) B`` and ``C = B^T diag(c) B``, where ``B`` (elements x points)
  is the signed incidence matrix: row e has +1 at one end and -1 at the other
  (nothing for the ground). Its diagonal ``K_jj`` is the sum of the stiffnesses
  attached to point j, its off-diagonal ``K_ij = -k_e`` for the element joining
  i and j, exactly as written out in eq. 3.1 and 3.2.

All values are SI: kg, N/m, N s/m.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ModelError

__all__ = ["Point", "Element", "Model", "GROUND", "SEGMENTS"]

GROUND = "ground"

#: Body segments used to compare models point by point (paper Fig. 5, eq. 4.9).
SEGMENTS = ("shoulder-arm", "elbow-forearm-wrist", "hand-tool")


def _check_number(value, where: str, *, positive: bool) -> float:
    """Return ``value`` as float, or raise a one-line ModelError naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ModelError(f"{where} must be a number, got {value!r}")
    x = float(value)
    if positive:
        if not (math.isfinite(x) and x > 0):
            raise ModelError(f"{where} must be > 0 and finite, got {value!r}")
    elif not (math.isfinite(x) and x >= 0):
        raise ModelError(f"{where} must be >= 0 and finite, got {value!r}")
    return x


@dataclass(frozen=True)
class Point:
    """A point of reduction.

    Parameters
    ----------
    id : str
        Identifier used by the elements (``"z1"``).
    label : str
        Anatomical name (``"Upper arm-shoulder"``).
    mass : float
        Body mass lumped on the point [kg], without the tool mass.
    segment : str, optional
        Body segment for the comparison of shares, one of :data:`SEGMENTS`.
    """

    id: str
    label: str
    mass: float
    segment: str | None = None

    def __post_init__(self):
        if not isinstance(self.id, str) or not self.id or self.id == GROUND:
            raise ModelError(f"point id must be a non-empty string other than 'ground', got {self.id!r}")
        object.__setattr__(self, "mass", _check_number(self.mass, f"points.{self.id}.mass", positive=True))
        if self.segment is not None and self.segment not in SEGMENTS:
            raise ModelError(
                f"points.{self.id}.segment must be one of {', '.join(SEGMENTS)}, got {self.segment!r}"
            )


@dataclass(frozen=True)
class Element:
    """A spring and a viscous damper in parallel between two points (or a point and ground).

    Parameters
    ----------
    between : tuple of str
        The two ends: point ids, or ``"ground"`` for one of them.
    k : float
        Stiffness [N/m], >= 0.
    c : float
        Damping coefficient [N s/m], >= 0.
    name : str, optional
        Identifier; defaults to ``"a-b"`` from the two ends (``"z2-z4"``).
    segment : str, optional
        Body segment the element's absorbed power is counted in, one of
        :data:`SEGMENTS`; overrides the default rule of
        :func:`harmonic.quantities.element_segments`.
    """

    between: tuple[str, str]
    k: float
    c: float
    name: str = ""
    segment: str | None = None

    def __post_init__(self):
        ends = tuple(self.between)
        if len(ends) != 2 or not all(isinstance(e, str) for e in ends):
            raise ModelError(f"element between must be two point ids, got {self.between!r}")
        if ends[0] == ends[1]:
            raise ModelError(f"element between must join two different points, got {list(ends)!r}")
        object.__setattr__(self, "between", ends)
        if not self.name:
            object.__setattr__(self, "name", f"{ends[0]}-{ends[1]}")
        object.__setattr__(self, "k", _check_number(self.k, f"elements.{self.name}.k", positive=False))
        object.__setattr__(self, "c", _check_number(self.c, f"elements.{self.name}.c", positive=False))
        if self.segment is not None and self.segment not in SEGMENTS:
            raise ModelError(
                f"elements.{self.name}.segment must be one of {', '.join(SEGMENTS)}, got {self.segment!r}"
            )


@dataclass(frozen=True)
class Model:
    """A hand-arm-tool model: points, elements, the drive point and the tool mass.

    Points are numbered 1..n in the order given. Instances are immutable; derive
    variants with :func:`dataclasses.replace` or :meth:`with_parameters`.

    Examples
    --------
    >>> m = Model(name="one mass", drive="z1",
    ...           points=(Point("z1", "mass", 1.0),),
    ...           elements=(Element(("ground", "z1"), k=100.0, c=2.0),),
    ...           tool_mass=0.5)
    >>> M, C, K = m.matrices()
    >>> M, C, K
    (array([[1.5]]), array([[2.]]), array([[100.]]))
    """

    name: str
    drive: str
    points: tuple[Point, ...]
    elements: tuple[Element, ...]
    tool_mass: float = 6.0
    source: str = ""
    id: str = ""
    path: str | None = field(default=None, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "points", tuple(self.points))
        object.__setattr__(self, "elements", tuple(self.elements))
        object.__setattr__(self, "tool_mass", _check_number(self.tool_mass, "tool_mass", positive=False))
        if not self.points:
            raise ModelError("points: a model needs at least one point")
        ids = [p.id for p in self.points]
        seen = set()
        for i in ids:
            if i in seen:
                raise ModelError(f"points.{i}: duplicate point id {i!r}")
            seen.add(i)
        if self.drive not in seen:
            raise ModelError(f"drive must name one of the points ({', '.join(ids)}), got {self.drive!r}")
        names = set()
        for e in self.elements:
            for end in e.between:
                if end != GROUND and end not in seen:
                    raise ModelError(f"elements.{e.name}.between names unknown point {end!r}")
            if e.name in names:
                raise ModelError(f"elements.{e.name}: duplicate element id {e.name!r}; give it a distinct 'name'")
            names.add(e.name)
        self._check_grounded()

    def _check_grounded(self) -> None:
        """Every point must reach the ground through springs (k > 0): no rigid-body mode."""
        reached = {GROUND}
        changed = True
        while changed:
            changed = False
            for e in self.elements:
                a, b = e.between
                if e.k > 0 and (a in reached) != (b in reached):
                    reached.update((a, b))
                    changed = True
        loose = [p.id for p in self.points if p.id not in reached]
        if loose:
            raise ModelError(
                f"points {', '.join(loose)} are not tied to ground through springs (k > 0): "
                "the model would have a free rigid-body motion"
            )

    # ------------------------------------------------------------------ structure
    @property
    def n(self) -> int:
        """Number of points of reduction."""
        return len(self.points)

    @property
    def point_ids(self) -> tuple[str, ...]:
        return tuple(p.id for p in self.points)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(p.label for p in self.points)

    @property
    def drive_index(self) -> int:
        """0-based index of the drive point."""
        return self.point_ids.index(self.drive)

    @property
    def masses(self) -> np.ndarray:
        """Body masses (n,) [kg] without the tool mass."""
        return np.array([p.mass for p in self.points])

    @property
    def stiffnesses(self) -> np.ndarray:
        """Element stiffnesses (e,) [N/m]."""
        return np.array([e.k for e in self.elements], dtype=float)

    @property
    def dampings(self) -> np.ndarray:
        """Element damping coefficients (e,) [N s/m]."""
        return np.array([e.c for e in self.elements], dtype=float)

    def incidence(self) -> np.ndarray:
        """Signed incidence matrix B, shape (e, n): +1 at the first end, -1 at the second."""
        index = {pid: i for i, pid in enumerate(self.point_ids)}
        B = np.zeros((len(self.elements), self.n))
        for r, e in enumerate(self.elements):
            a, b = e.between
            if a != GROUND:
                B[r, index[a]] += 1.0
            if b != GROUND:
                B[r, index[b]] -= 1.0
        return B

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mass, damping and stiffness matrices ``(M, C, K)``, each (n, n), in point order.

        The tool mass is added on the drive point (eq. 3.1: ``m3 + mN``; eq. 3.2:
        ``m4 + m5 + mN``).
        """
        from .assemble import assemble

        m, C, K = assemble(self.masses, self.stiffnesses, self.dampings, self.incidence(),
                           drive=self.drive_index, tool_mass=self.tool_mass)
        return np.diag(m), C, K

    # ----------------------------------------------------------------- parameters
    def parameters(self) -> dict[str, float]:
        """All parameters by name: ``"<point>.mass"``, ``"<element>.k"``, ``"<element>.c"``, ``"tool_mass"``."""
        out = {f"{p.id}.mass": p.mass for p in self.points}
        for e in self.elements:
            out[f"{e.name}.k"] = e.k
            out[f"{e.name}.c"] = e.c
        out["tool_mass"] = self.tool_mass
        return out

    def with_parameters(self, **values: float) -> "Model":
        """A copy with some parameters changed, by the names of :meth:`parameters`.

        Examples
        --------
        >>> from harmonic import load
        >>> load("dong2007-v1").with_parameters(tool_mass=3.0, **{"z2-z4.k": 1e4}).parameters()["z2-z4.k"]
        10000.0
        """
        points = {p.id: p for p in self.points}
        elements = {e.name: e for e in self.elements}
        tool_mass = self.tool_mass
        for name, v in values.items():
            if name == "tool_mass":
                tool_mass = v
                continue
            owner, _, attr = name.rpartition(".")
            if attr == "mass" and owner in points:
                points[owner] = dataclasses.replace(points[owner], mass=v)
            elif attr in ("k", "c") and owner in elements:
                elements[owner] = dataclasses.replace(elements[owner], **{attr: v})
            else:
                raise ModelError(f"unknown parameter {name!r} for model {self.id or self.name!r}; "
                                 f"known: {', '.join(self.parameters())}")
        return dataclasses.replace(self, points=tuple(points.values()),
                                   elements=tuple(elements.values()), tool_mass=tool_mass)
