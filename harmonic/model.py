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


def _check_text(value, where: str, *, empty: bool = True) -> str:
    """A string without NUL or other control characters (they break files and terminals), or a ModelError."""
    if not isinstance(value, str):
        raise ModelError(f"{where} must be a string, got {value!r}")
    if not empty and not value:
        raise ModelError(f"{where} must be a non-empty string")
    bad = next((ch for ch in value if ord(ch) < 32 and ch not in "\t" or ord(ch) == 127), None)
    if bad is not None:
        raise ModelError(f"{where} must not contain control characters, got {value[:40]!r}")
    if len(value) > MAX_TEXT:
        raise ModelError(f"{where} is {len(value)} characters long, at most {MAX_TEXT} are allowed")
    return value


#: Longest id, label or source text accepted [characters].
MAX_TEXT = 1000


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
        Body mass lumped on the point [kg], without the tool mass; > 0, except on
        a drive point that carries a tool mass > 0 (a glove's handle), where it may be 0.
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
        _check_text(self.id, f"points.{self.id!r} id")
        _check_text(self.label, f"points.{self.id}.label")
        where = f"points.{self.id}.mass"
        zero = (isinstance(self.mass, (int, float, np.integer, np.floating)) and not isinstance(self.mass, bool)
                and self.mass == 0)       # zero is allowed here; the Model allows it on the drive point only
        object.__setattr__(self, "mass", 0.0 if zero else _check_number(self.mass, where, positive=True))
        if self.segment is not None and (not isinstance(self.segment, str) or self.segment not in SEGMENTS):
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
        if isinstance(self.name, str) and self.name:
            _check_text(self.name, f"elements.{self.name!r} name")
        where = f"elements.{self.name}" if isinstance(self.name, str) and self.name else "elements"
        try:
            ends = tuple(self.between)
        except TypeError:
            ends = ()
        if len(ends) != 2 or not all(isinstance(e, str) and e for e in ends):
            raise ModelError(f"{where}.between must be two point ids, got {self.between!r}")
        for end in ends:
            _check_text(end, f"{where}.between")
        if ends[0] == ends[1]:
            raise ModelError(f"{where}.between must join two different points, got {list(ends)!r}")
        object.__setattr__(self, "between", ends)
        if not self.name:
            object.__setattr__(self, "name", f"{ends[0]}-{ends[1]}")
        elif not isinstance(self.name, str):
            raise ModelError(f"elements.{ends[0]}-{ends[1]}.name must be a string, got {self.name!r}")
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
        for attr in ("name", "source", "id"):
            _check_text(getattr(self, attr), attr)
        if not isinstance(self.drive, str):
            raise ModelError(f"drive must be a point id string, got {self.drive!r}")
        if not self.points:
            raise ModelError("points: a model needs at least one point")
        ids = [p.id for p in self.points]
        seen = set()
        for i in ids:
            if i in seen:
                raise ModelError(f"points.{i}: duplicate point id {i!r}")
            seen.add(i)
        if self.drive not in seen:
            shown = ", ".join(ids[:10]) + (", ..." if len(ids) > 10 else "")
            raise ModelError(f"drive must name one of the points ({shown}), got {self.drive!r}")
        names = set()
        for e in self.elements:
            for end in e.between:
                if end != GROUND and end not in seen:
                    raise ModelError(f"elements.{e.name}.between names unknown point {end!r}")
            if e.name in names:
                raise ModelError(f"elements.{e.name}: duplicate element id {e.name!r}; give it a distinct 'name'")
            names.add(e.name)
        for p in self.points:          # a point of zero body mass only as the drive point, carrying the tool mass
            if p.mass == 0 and (p.id != self.drive or self.tool_mass == 0):
                raise ModelError(f"points.{p.id}.mass must be > 0 and finite, got 0.0 (only the drive point may have "
                                 "no mass of its own, when a tool mass > 0 sits on it)")
        self._check_grounded()

    def _check_grounded(self) -> None:
        """Every point must reach the ground through springs (k > 0): no rigid-body mode (a linear-time search)."""
        neighbours: dict[str, list[str]] = {}
        for e in self.elements:
            if e.k > 0:
                a, b = e.between
                neighbours.setdefault(a, []).append(b)
                neighbours.setdefault(b, []).append(a)
        reached = {GROUND}
        todo = [GROUND]
        while todo:
            for other in neighbours.get(todo.pop(), ()):
                if other not in reached:
                    reached.add(other)
                    todo.append(other)
        loose = [p.id for p in self.points if p.id not in reached]
        if loose:
            shown = ", ".join(loose[:10]) + (f" and {len(loose) - 10} more" if len(loose) > 10 else "")
            raise ModelError(
                f"points {shown} are not tied to ground through springs (k > 0): "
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

    def ends(self) -> tuple[np.ndarray, np.ndarray]:
        """The ends ``(a, b)`` of every element, (e,) each: 0-based point indices, ``-1`` for the ground.

        The linear-size form of :meth:`incidence` (``B[e, a[e]] = +1``, ``B[e, b[e]] = -1``).

        Examples
        --------
        >>> from harmonic import load
        >>> load("iso10068-z").ends()
        (array([-1,  0,  1]), array([0, 1, 2]))
        """
        index = {pid: i for i, pid in enumerate(self.point_ids)}
        index[GROUND] = -1
        a = np.array([index[e.between[0]] for e in self.elements], dtype=np.intp)
        b = np.array([index[e.between[1]] for e in self.elements], dtype=np.intp)
        return a, b

    def incidence(self) -> np.ndarray:
        """Signed incidence matrix B, shape (e, n): +1 at the first end, -1 at the second.

        Dense (e x n): refused in one line if it cannot fit in memory; :meth:`ends` is
        the linear-size form.
        """
        from .limits import check_memory

        check_memory(8.0 * len(self.elements) * self.n, what=f"the incidence matrix of {self.id or self.name!r} "
                     f"({len(self.elements)} elements x {self.n} points)", hint="use Model.ends()")
        a, b = self.ends()
        B = np.zeros((len(self.elements), self.n))
        rows = np.arange(len(self.elements))
        B[rows[a >= 0], a[a >= 0]] += 1.0
        B[rows[b >= 0], b[b >= 0]] -= 1.0
        return B

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mass, damping and stiffness matrices ``(M, C, K)``, each (n, n), in point order.

        The tool mass is added on the drive point (eq. 3.1: ``m3 + mN``; eq. 3.2:
        ``m4 + m5 + mN``).
        """
        from .assemble import assemble
        from .limits import check_memory

        check_memory(3 * 8.0 * self.n * self.n, what=f"the matrices of {self.id or self.name!r} ({self.n} points)",
                     hint="a model of this size needs a sparse solver; use fewer points")
        m, C, K = assemble(self.masses, self.stiffnesses, self.dampings, self.ends(),
                           drive=self.drive_index, tool_mass=self.tool_mass)
        return np.diag(m), C, K

    def to_toml(self) -> str:
        """The model file of this model (:func:`harmonic.modelwriter.to_toml`): ``load`` reads it back identically."""
        from .modelwriter import to_toml

        return to_toml(self)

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
