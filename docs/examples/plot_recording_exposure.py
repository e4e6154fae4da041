"""
A recording's exposure, and where its energy goes in the arm
============================================================

A synthetic tri-axial handle recording (10 kHz, 4 s) made of a few sines on the
record's FFT bins plus a little noise. ISO 5349-1 gives its weighted RMS per axis
:math:`a_{hw}`, the vibration total value :math:`a_{hv}`, :math:`A(8)` for 3 h a day
and the EU verdict; the ISO 10068 x, y and z models, each driven by its own axis,
say where the energy goes. The recording is synthetic: the sines are chosen, not
measured.
"""

import matplotlib.pyplot as plt
import numpy as np

import harmonic

rate, seconds = 10_000.0, 4.0
t = np.arange(int(rate * seconds)) / rate
rng = np.random.default_rng(5349)
lines = {"x": [(31.25, 6.0), (125.0, 3.0)], "y": [(40.0, 4.0), (250.0, 2.0)], "z": [(62.5, 8.0), (500.0, 3.0)]}
samples = np.array([sum(a * np.sin(2 * np.pi * f * t) for f, a in lines[axis]) for axis in "xyz"])
samples += 0.05 * rng.standard_normal(samples.shape)
rec = harmonic.Recording(samples, rate, axes=("x", "y", "z"), name="synthetic grinder")

# %%
# Exposure (ISO 5349-1, EU 2002/44/EC)
# ------------------------------------
ex = harmonic.exposure([rec], durations=["3h"])
task = ex.task.values[0]
for axis in ex.axis.values:
    print(f"a_hw,{axis} = {float(ex.a_hw.sel(task=task, axis=axis)):.3f} m/s^2")
print(f"a_hv = {float(ex.a_hv.sel(task=task)):.3f} m/s^2, A(8) for 3 h = {float(ex.A8):.2f} m/s^2 "
      f"({ex.attrs['verdict']}); {float(ex.points_total):.0f} exposure points; "
      f"action value reached after {float(ex.time_to_action.sel(task=task)):.1f} h, "
      f"limit value after {float(ex.time_to_limit.sel(task=task)):.1f} h; "
      f"D_y = {float(ex.years_to_blanching):.1f} years")

# %%
# The sines sit on the record's bins, so the weighted RMS has a closed form,
# :math:`a_{hw}^2 = \sum_k (A_k |W_h(f_k)|)^2 / 2`; the noise adds a little.
for axis in "xyz":
    closed = np.sqrt(sum((a * abs(complex(harmonic.wh(f)))) ** 2 / 2 for f, a in lines[axis]))
    print(f"a_hw,{axis}: closed form of the sines {closed:.3f} m/s^2")

# %%
# Third-octave spectra, unweighted and weighted
# ---------------------------------------------
fig, axes = plt.subplots(1, 3, figsize=(11, 3.2), sharey=True, layout="constrained")
for ax, axis in zip(axes, ex.axis.values):
    for w in ex.weighting.values:
        ax.loglog(ex.band, ex.band_rms.sel(task=task, axis=axis, weighting=w), "o-", ms=3, label=str(w))
    ax.set_title(f"axis {axis}")
    ax.set_xlabel("one-third-octave band [Hz]")
axes[0].set_ylabel("band RMS [m/s²]")
axes[0].legend()

# %%
# The body under the recording
# ----------------------------
# Each axis drives the ISO 10068 model of its direction (the directions are
# independent in ISO 10068); the record is read as one period, its FFT lines are
# the excitation. The absorbed power per segment adds over the axes.
body = harmonic.respond({"x": "iso10068-x", "y": "iso10068-y", "z": "iso10068-z"}, rec, as_="periodic")
absorbed = body.absorbed_segment.squeeze(("excitation", "frequency"))       # (axis, segment) [W]
names = body["segment_name"].values if "segment_name" in body else body["segment"].values
fig, ax = plt.subplots(figsize=(6, 3.2), layout="constrained")
bottom = np.zeros(absorbed.sizes["axis"])
for i, name in enumerate(names):
    ax.bar([str(a) for a in absorbed.axis.values], 1e3 * absorbed.isel(segment=i).values, bottom=bottom, label=str(name))
    bottom += 1e3 * absorbed.isel(segment=i).values
ax.set_ylabel("mean absorbed power [mW]")
ax.set_title("where the recording's energy goes")
ax.legend(fontsize=8)
plt.show()
