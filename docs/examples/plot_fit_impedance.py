"""
Fitting a model to a measured impedance
=======================================

The "measurements" here are the ISO 10068 z model's own driving-point impedance at
the one-third-octave centres 10-500 Hz (no tool). First, noise-free: from a start
with every body parameter 40 % off, :func:`harmonic.fit` (multi-start by default)
recovers the model. Then with 1 % noise on the modulus and 0.5 degree on the phase:
the standard errors say which parameters the impedance alone determines, and which
it barely constrains.
"""

import warnings

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

import harmonic

centres = np.array([10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500.0])
truth = harmonic.load("iso10068-z", tool_mass=0.0)
Z = harmonic.responses(truth, centres, tool_mass=0.0).impedance.squeeze("variant", drop=True)
measured = xr.DataArray(Z.values, coords={"frequency": centres}, dims="frequency")

free = [name for name in truth.parameters() if name != "tool_mass"]
signs = np.random.default_rng(7).choice([0.6, 1.4], size=len(free))
start = truth.with_parameters(**{n: truth.parameters()[n] * s for n, s in zip(free, signs)})

# %%
# Noise-free recovery from 40 % off
# ---------------------------------
with warnings.catch_warnings():
    warnings.simplefilter("ignore", harmonic.FitWarning)       # correlated pairs are reported, rightly
    exact = harmonic.fit(start, measured, free=free)
worst = max(abs(exact.parameters[n] / truth.parameters()[n] - 1) for n in free)
print(f"{exact.message}; worst relative error of the 9 parameters: {worst:.1e}")

# %%
# With measurement noise: standard errors
# ---------------------------------------
rng = np.random.default_rng(10068)
noisy = measured * (1 + 0.01 * rng.standard_normal(len(centres))) * np.exp(1j * np.radians(0.5 * rng.standard_normal(len(centres))))
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always", harmonic.FitWarning)
    result = harmonic.fit(start, noisy, free=free)
for w in caught:
    print("warning:", w.message)
print(f"{'parameter':12s} {'fitted':>10s} {'stderr':>9s} {'true':>10s}")
for name in free:
    print(f"{name:12s} {result.parameters[name]:10.4g} {result.stderr[name]:9.2g} {truth.parameters()[name]:10.4g}")

# %%
# Data against the fitted model
# -----------------------------
fine = np.geomspace(8, 600, 200)
fitted = harmonic.responses(result.model, fine, tool_mass=0.0).impedance.squeeze("variant", drop=True)
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6, 5), layout="constrained")
ax1.loglog(centres, np.abs(noisy), "o", label="data (1 % noise)")
ax1.loglog(fine, np.abs(fitted), label="fitted model")
ax2.semilogx(centres, np.degrees(np.angle(noisy)), "o")
ax2.semilogx(fine, np.degrees(np.angle(fitted)))
ax1.set_ylabel("|Z| [N s/m]")
ax2.set_ylabel("phase [deg]")
ax2.set_xlabel("frequency [Hz]")
ax1.legend()

# %%
# A fitted model is a model file: every command takes it.
print(result.model.to_toml().splitlines()[0])
plt.show()
