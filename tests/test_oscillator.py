"""Tier 1: a one-mass oscillator solved by hand.

Body mass m on a spring k and damper c to ground, tool mass mN on it, force
F0 sin(wt). By hand:

    Z = F0 / (k - w^2 (m + mN) + i w c),   z(t) = Im(Z e^{iwt})

steady RMS powers (RMS(xy)^2 = mean(xy)^2 + |X|^2 |Y|^2 / 8 of two same-frequency harmonics, with |V| = w|Z|,
|A| = w^2|Z|):

    inertia    = M w^3 |Z|^2 / sqrt(8)
    loss       = c w^2 |Z|^2 sqrt(3/8)
    elasticity = k w |Z|^2 / sqrt(8)

From rest, z(t) = Im(Z e^{iwt}) + e^{-zeta wn t} (A cos(wd t) + B sin(wd t)) with A,
B fixed by z(0) = z'(0) = 0; the window RMS is integrated from this formula with
mpmath at 30 digits, independently of harmonic's exponential sums.
"""

import math

import mpmath
import numpy as np
import pytest

import harmonic
from harmonic import Element, Model, Point

M_BODY, K, C, MN, F0 = 0.7, 2.0e4, 35.0, 1.3, 150.0


def one_mass():
    return Model(name="one mass", drive="z1", points=(Point("z1", "mass", M_BODY),),
                 elements=(Element(("ground", "z1"), k=K, c=C),), tool_mass=MN)


def hand_steady(f):
    w = 2 * math.pi * f
    Mt = M_BODY + MN
    Z = F0 / (K - w * w * Mt + 1j * w * C)
    z2 = abs(Z) ** 2
    return Z, {"inertia": Mt * w**3 * z2 / math.sqrt(8), "loss": C * w * w * z2 * math.sqrt(3 / 8),
               "elasticity": K * w * z2 / math.sqrt(8)}


def hand_window(f, T):
    mpmath.mp.dps = 30
    Mt = mpmath.mpf(M_BODY + MN)
    k, c, F = mpmath.mpf(K), mpmath.mpf(C), mpmath.mpf(F0)
    w = 2 * mpmath.pi * mpmath.mpf(f)
    Z = F / (k - w * w * Mt + 1j * w * c)
    wn = mpmath.sqrt(k / Mt)
    zeta = c / (2 * mpmath.sqrt(k * Mt))
    wd = wn * mpmath.sqrt(1 - zeta**2)
    s = zeta * wn
    # z_ss(0) = Im Z, z_ss'(0) = w Re Z; transient starts at minus those.
    A = -Z.imag
    B = (-w * Z.real + s * A) / wd

    def z(t, order=0):
        """d^order z / dt^order of the hand solution (steady part + damped transient)."""
        ss = ((1j * w) ** order * Z * mpmath.expj(w * t)).imag
        lam = -s + 1j * wd          # transient = Re((A - iB) e^{lam t})
        tr = ((A - 1j * B) * lam**order * mpmath.exp(lam * t)).real
        return ss + tr

    products = {"inertia": lambda t: Mt * z(t, 2) * z(t, 1), "loss": lambda t: c * z(t, 1) ** 2,
                "elasticity": lambda t: k * z(t) * z(t, 1)}
    nodes = mpmath.linspace(0, T, 4 * int(math.ceil(T * f)) + 1)
    return {kind: float(mpmath.sqrt(mpmath.quad(lambda t: p(t) ** 2, nodes) / T)) for kind, p in products.items()}


@pytest.mark.parametrize("f", [3.0, 14.0, 250.0])
def test_steady_state_by_hand(f):
    Z, expected = hand_steady(f)
    ds = harmonic.sweep([one_mass()], [f], force=F0, tool_mass=MN)
    got = ds.sel(variant="one mass", frequency=f, point=1)
    assert got.displacement.item() == pytest.approx(Z, rel=1e-12)
    for kind, value in expected.items():
        assert got[kind].item() == pytest.approx(value, rel=1e-12), kind
    assert ds.total.item() == pytest.approx(sum(expected.values()), rel=1e-12)
    assert ds.share.item() == pytest.approx(100.0, rel=1e-12)


@pytest.mark.parametrize("f, T", [(14.0, 0.3), (3.0, 1.1)])
def test_window_from_rest_by_hand(f, T):
    expected = hand_window(f, T)
    ds = harmonic.sweep([one_mass()], [f], force=F0, tool_mass=MN, window=T)
    for kind, value in expected.items():
        assert ds[kind].item() == pytest.approx(value, rel=1e-12), kind


def test_window_is_not_the_steady_state_for_short_windows():
    """The start-up transient is in the window measure: at 0.3 s it differs from steady state by > 1 %."""
    f = 14.0
    w = harmonic.sweep([one_mass()], [f], force=F0, tool_mass=MN, window=0.3)
    s = harmonic.sweep([one_mass()], [f], force=F0, tool_mass=MN)
    assert not np.allclose(w.elasticity, s.elasticity, rtol=1e-2)
