"""Harmonic sums chosen automatically meet their stated tolerance, and say so in one line where they cannot.

A prescribed-acceleration pulse train and a sampled waveform (``Periodic.from_samples(harmonics=None)``)
are summed over harmonics: H is the fewest that leave out at most ``TRUNCATION`` (1e-10) of the dynamic
mean square; where the most harmonics allowed do not reach it, one HarmonicWarning line. References: the
closed-form mean square of a pulse train, ``P^2 (d kappa - (d S0)^2)`` (kappa = 1/2 for a half-sine,
``S0 = 2 / pi``), and a waveform's full discrete spectrum.
"""

import math
import warnings

import numpy as np
import pytest

import harmonic
from harmonic.errors import HarmonicWarning
from harmonic.excitation import TRUNCATION, Periodic, PulseTrain


def _no_warning(fn):
    with warnings.catch_warnings():
        warnings.simplefilter("error", HarmonicWarning)
        return fn()


def test_acceleration_pulse_train_meets_the_stated_truncation():
    p = PulseTrain(50.0, 40.0, 3e-3, quantity="acceleration")
    d = 3e-3 * 40.0
    exact = 50.0 ** 2 * (d / 2 - (2 * d / math.pi) ** 2)                 # closed-form dynamic mean square
    q = _no_warning(p.harmonic_sum)
    kept = sum(abs(c) ** 2 for c in q.harmonics) / 2
    assert 0 <= 1 - kept / exact <= TRUNCATION
    fewer = sum(abs(c) ** 2 for c in q.harmonics[:-1]) / 2
    assert 1 - fewer / exact > TRUNCATION                                 # the fewest that do
    ds = _no_warning(lambda: harmonic.respond("dong2007-v2", p))
    assert abs(float(ds.a_rms.squeeze()) / math.sqrt(exact) - 1) <= TRUNCATION   # the drive point moves as told


def test_rectangular_acceleration_pulses_warn_in_one_line():
    p = PulseTrain(50.0, 40.0, 2e-3, shape="rectangular", quantity="acceleration")   # |A_k| ~ 1/k
    with pytest.warns(HarmonicWarning) as rec:
        harmonic.respond("iso10068-z", p)
    messages = [str(w.message) for w in rec if issubclass(w.category, HarmonicWarning)]
    assert len(messages) == 1 and "\n" not in messages[0] and f"tolerance {TRUNCATION:g}" in messages[0]


def test_sampled_waveform_meets_the_stated_truncation():
    t = np.arange(512) / 512
    x = np.exp(np.cos(2 * np.pi * t))                                   # smooth: |c_k| ~ 1 / (2^k k!)
    p = _no_warning(lambda: Periodic.from_samples(x, 25.0))
    power = np.abs(np.fft.rfft(x)[1:256]) ** 2
    tail = power[len(p.harmonics):].sum() / power.sum()
    assert tail <= TRUNCATION and power[len(p.harmonics) - 1:].sum() / power.sum() > TRUNCATION


def test_sampled_waveform_with_a_jump_warns_in_one_line():
    t = np.arange(256) / 256
    x = np.where(t < 0.3, 100.0, 0.0)                                   # a jump: the spectrum falls as 1/k
    with pytest.warns(HarmonicWarning) as rec:
        p = Periodic.from_samples(x, 25.0)
    messages = [str(w.message) for w in rec if issubclass(w.category, HarmonicWarning)]
    assert len(messages) == 1 and "\n" not in messages[0] and "sample the waveform finer" in messages[0]
    assert len(p.harmonics) == 127


def test_user_harmonics_are_taken_whole_without_a_word():
    p = Periodic(30.0, {1: 100.0, 7: 20j, 40: 3.0})
    ds = _no_warning(lambda: harmonic.respond("iso10068-z", p))
    assert float(ds.force_rms.squeeze()) == pytest.approx(math.sqrt((100.0 ** 2 + 20.0 ** 2 + 3.0 ** 2) / 2),
                                                           rel=1e-14)
