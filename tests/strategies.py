"""Hypothesis strategies: random connected, grounded, passive mass-spring-damper networks."""

from __future__ import annotations

from hypothesis import strategies as st

from harmonic import Element, Model, Point


def log_uniform(lo: float, hi: float):
    """Floats spread evenly over the decades between lo and hi."""
    import math

    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)


@st.composite
def networks(draw, *, max_points: int = 6, zero_damping: bool = False) -> Model:
    """A model of 1..max_points points: a spanning tree to ground (k > 0) plus extra elements.

    Masses 1e-2..1e2 kg, stiffnesses 1e2..1e6 N/m, damping 1..1e3 N s/m (some
    dampers 0 when ``zero_damping``; at least the tree keeps every point damped
    otherwise), tool mass 0..10 kg on a random drive point.
    """
    n = draw(st.integers(1, max_points))
    ids = [f"p{i + 1}" for i in range(n)]
    points = tuple(Point(pid, f"point {pid}", draw(log_uniform(1e-2, 1e2))) for pid in ids)
    damping = st.one_of(st.just(0.0), log_uniform(1.0, 1e3)) if zero_damping else log_uniform(1.0, 1e3)
    elements = []
    pairs = set()
    for i, pid in enumerate(ids):
        other = draw(st.sampled_from(["ground", *ids[:i]]))
        elements.append(Element((other, pid), k=draw(log_uniform(1e2, 1e6)), c=draw(damping)))
        pairs.add(frozenset((other, pid)))
    extra = draw(st.lists(st.tuples(st.sampled_from(["ground", *ids]), st.sampled_from(ids)), max_size=n))
    for a, b in extra:
        if a != b and frozenset((a, b)) not in pairs:
            pairs.add(frozenset((a, b)))
            elements.append(Element((a, b), k=draw(log_uniform(1e2, 1e6)), c=draw(damping)))
    return Model(name="random", id="random", drive=draw(st.sampled_from(ids)), points=points,
                 elements=tuple(elements), tool_mass=draw(st.floats(0.0, 10.0)))


frequencies = log_uniform(0.5, 2000.0)
