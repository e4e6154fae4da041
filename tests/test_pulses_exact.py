"""Pulse trains are exact: the periodic state under the pulses themselves, no harmonics kept.

References, each independent of harmonic.engine.periodic:
- mpmath (tests/mpref.py): the periodic state as exponential sums at 40 digits, piece by piece
  (rectangular and half-sine pulses are sums of exponentials on each piece);
- Richardson extrapolation of harmonic sums of H, 2H, 4H harmonics (respond's Periodic path, FFT
  sampling), for every shape including the triangle (|F_k| ~ 1/k^2, errors ~H^-3);
- time stepping of the pulses themselves (validation.forced, DOP853 restarted at every kink).
"""

import math

import mpmath as mp
import numpy as np
import pytest

import harmonic
from harmonic import Element, Model, Point
from harmonic.excitation import PulseTrain
from harmonic.sweep import model_arrays

import mpref

SCALARS = ("a_rms", "a_hw", "input_power")
POINTS = ("inertia", "loss", "elasticity")


def two(tool):
    return Model(name="two", id="two", drive="z2", tool_mass=tool,
                 points=(Point("z1", "arm", 3.0, "shoulder-arm"), Point("z2", "hand", 0.4, "hand-tool")),
                 elements=(Element(("ground", "z1"), k=2e4, c=60.0), Element(("z1", "z2"), k=8e3, c=25.0)))


def pieces(p: PulseTrain, *, static=False):
    """The pulse train as mpref pieces ``(L, [(a, mu)])``, ``F = sum a e^{mu t}``, less its mean unless static."""
    P, w, T = p.peak, p.width, 1.0 / p.rate
    m = 0.0 if static else p.mean
    if p.shape == "rectangular":
        return [(w, [(P - m, 0)]), (T - w, [(-m, 0)])]
    nu = math.pi / w                                    # P sin(nu t) = P (e^{i nu t} - e^{-i nu t}) / 2i
    return [(w, [(P / 2j, 1j * nu), (-P / 2j, -1j * nu), (-m, 0)]), (T - w, [(-m, 0)])]


def _err(ds, ref, keys):
    out = {}
    for k in keys:
        got = np.atleast_1d(ds[k].values.ravel()[:2] if k in POINTS else float(ds[k].squeeze()))
        r = np.array([float(mp.re(x)) for x in np.atleast_1d(ref[k])])
        out[k] = float(np.max(np.abs(got / r - 1)))
    return out


@pytest.mark.parametrize("shape, rate, width, tool", [
    ("half-sine", 30.0, 4e-3, 6.0), ("half-sine", 0.336, 4e-3, 0.0),      # a slow blow rate, no tool
    ("rectangular", 100.0, 9e-3, 2.0), ("rectangular", 5.0, 1e-4, 6.0),    # a wide and a very narrow pulse
])
def test_periodic_state_against_mpmath(shape, rate, width, tool):
    p = PulseTrain(500.0, rate, width, shape=shape)
    model = two(tool)
    m, C, K = model_arrays(model)
    ref = mpref.response_means((m.tolist(), C.tolist(), K.tolist()), model.drive_index, pieces(p), periodic=True,
                               dps=40)
    err = _err(harmonic.respond(model, p), ref, SCALARS + POINTS)
    assert max(err.values()) < 1e-10, err


def test_window_from_rest_under_pulses_against_mpmath():
    p = PulseTrain(300.0, 30.0, 6e-3, shape="half-sine")
    model = two(6.0)
    m, C, K = model_arrays(model)
    T = 2.4 / 30.0                                      # two periods and 0.4 of one (inside the gap)
    one = pieces(p, static=True)
    parts = one + one + [one[0], (T - 2 / 30.0 - 6e-3, one[1][1])]
    ref = mpref.response_means((m.tolist(), C.tolist(), K.tolist()), model.drive_index, parts, periodic=False,
                               dps=40)
    err = _err(harmonic.respond(model, p, window=T, static=True), ref, SCALARS + POINTS)
    assert max(err.values()) < 1e-10, err


def _richardson(values):
    """Limit of a sequence at H, 2H, 4H with an error ~ c H^-p (p estimated); the last value where converged."""
    a, b, c = values
    if abs(b - c) <= 1e-15 * abs(c) or (a - b) / (b - c) <= 1.5:
        return c
    p = math.log2((a - b) / (b - c))
    return c + (c - b) / (2 ** p - 1)


@pytest.mark.parametrize("shape, rate, width, tool", [
    ("triangular", 25.0, 4e-3, 6.0), ("triangular", 10.0, 2e-3, 0.0), ("half-sine", 25.0, 4e-3, 6.0),
])
def test_converged_harmonic_sums_of_every_shape(shape, rate, width, tool):
    """``d = width x rate`` rational (1/10, 1/50): H a multiple of its period, the tail is smooth in H."""
    exact = harmonic.respond("dong2007-v2", PulseTrain(500.0, rate, width, shape=shape), tool_mass=tool)
    sums = [harmonic.respond("dong2007-v2", PulseTrain(500.0, rate, width, shape=shape, harmonics=h).to_periodic(),
                             tool_mass=tool) for h in (2000, 4000, 8000)]
    for k in ("total", "input_power", "a_rms", "a_hw"):
        ref = _richardson([float(s[k].squeeze()) for s in sums])
        assert abs(float(exact[k].squeeze()) / ref - 1) < 1e-10, k


@pytest.mark.parametrize("shape", ["rectangular", "triangular"])        # half-sine: against mpmath above
def test_against_time_stepping_of_the_pulses(shape):
    from validation.forced import simulate_periodic

    p = PulseTrain(500.0, 30.0, 4e-3, shape=shape)
    num = simulate_periodic("dong2007-v2", p, waveform=True, rtol=1e-10)
    ds = harmonic.respond("dong2007-v2", p)
    for k in (*POINTS, "input_power", "absorbed", "a_rms", "a_hw"):
        x = np.atleast_1d(num[k])
        np.testing.assert_allclose(x, ds[k].values.ravel()[:x.size], rtol=1e-8, err_msg=k)


def test_balance_static_force_rms_and_harmonics_only_for_the_spectrum():
    p = PulseTrain(500.0, 30.0, 4e-3, shape="rectangular", harmonics=10)
    ds = harmonic.respond("all", p)
    np.testing.assert_allclose(ds.absorbed.sum("element"), ds.input_power, rtol=1e-12)
    d = 4e-3 * 30.0                                     # force_rms: the dynamic force, P sqrt(d (1 - d))
    np.testing.assert_allclose(ds.force_rms, 500.0 * math.sqrt(d * (1 - d)), rtol=1e-13)
    st = harmonic.respond("all", p, static=True)        # the static deflection changes the elasticity only
    np.testing.assert_allclose(st.force_rms, ds.force_rms, rtol=1e-13)
    for k in ("inertia", "loss", "input_power", "a_rms", "a_hw"):
        np.testing.assert_allclose(st[k], ds[k], rtol=1e-11, err_msg=k)
    assert np.all(st.elasticity.values[..., -1] != ds.elasticity.values[..., -1])
    more = harmonic.respond("all", PulseTrain(500.0, 30.0, 4e-3, shape="rectangular", harmonics=500))
    for k in ("total", "input_power", "a_rms", "a_hw"):                  # harmonics= sizes the spectrum only
        np.testing.assert_array_equal(more[k].values, ds[k].values)
    assert ds.sizes["line"] == 10 and more.sizes["line"] == 500


def test_batched_over_models_equals_one_model_at_a_time():
    """The five paper models in one batch (iso10068-z's 3 points padded to 4 with an unforced, decoupled point):
    another rounding of the same closed forms, both within 2e-12 of mpmath (next test)."""
    p = PulseTrain(500.0, [20.0, 45.0], 4e-3)
    batch = harmonic.respond("all", p)
    for v in batch.variant.values:
        one = harmonic.respond(str(v), p)
        for k in ("total", "input_power", "a_rms", "a_hw"):
            np.testing.assert_allclose(batch[k].sel(variant=v).values, one[k].values[0], rtol=1e-11, atol=0)


def test_padded_model_in_a_batch_against_mpmath():
    p = PulseTrain(500.0, 30.0, 4e-3)
    model = harmonic.load("iso10068-z")                 # 3 points, padded in the batch of the 4-point models
    m, C, K = model_arrays(model)
    ref = mpref.response_means((m.tolist(), C.tolist(), K.tolist()), model.drive_index, pieces(p), periodic=True,
                               dps=40)
    ds = harmonic.respond("all", p).sel(variant=["iso10068-z"])
    for k in SCALARS + POINTS:
        got = ds[k].values.ravel()[:model.n] if k in POINTS else np.atleast_1d(float(ds[k].squeeze()))
        r = np.array([float(mp.re(x)) for x in np.atleast_1d(ref[k])])
        np.testing.assert_allclose(got, r, rtol=1e-10, atol=0, err_msg=k)
    assert np.all(np.isnan(ds.inertia.values.ravel()[model.n:]))          # the padded point is not reported


def test_kept_diagonal_forms_are_bounded_in_bytes(monkeypatch):
    from harmonic.engine import periodic as engine

    monkeypatch.setattr(engine, "MODAL_CACHE_BYTES", 20000)            # about four 10 x 10 forms
    rng = np.random.default_rng(3)
    for _ in range(10):
        A = rng.normal(size=(10, 10)) - 12.0 * np.eye(10)
        lam = engine._decompose(A)[0]
        np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(np.linalg.eigvals(A)), rtol=1e-12)
    assert 0 < engine._MODAL_BYTES[0] <= 20000
    assert engine._MODAL_BYTES[0] == sum(v[-1] for v in engine._MODAL.values())


def _one(c):
    return Model(name="one", id=f"one-c{c:g}", drive="z1", tool_mass=0.0,
                 points=(Point("z1", "hand", 1.0, "hand-tool"),),
                 elements=(Element(("ground", "z1"), k=1e4, c=c),))


@pytest.mark.parametrize("window", [None, 0.3])
def test_a_batch_mixing_modal_and_dense_members_equals_each_alone(window):
    """c = 200 on 1 kg, 1e4 N/m is critically damped (a defective state matrix: the dense fallback); c = 60 is
    not. One batch of both gives each model's own result (it raised a shape error when the batch was split)."""
    from harmonic.engine.periodic import _Modal
    from harmonic.respond import _system

    models = [_one(60.0), _one(200.0), two(6.0)]
    assert [bool(_Modal(_system(m)[0][None]).well[0]) for m in models] == [True, False, True]
    p = PulseTrain(500.0, 30.0, 4e-3)
    both = harmonic.respond(models, p, window=window)
    for i, model in enumerate(models):
        alone = harmonic.respond(model, p, window=window)
        for k in ("a_rms", "a_hw", "input_power"):
            assert float(both[k].isel(variant=i).squeeze()) == pytest.approx(float(alone[k].squeeze()), rel=1e-12), k
