"""
An impact tool: pulse trains, absorbed power and A(8)
=====================================================

A hammer or a breaker strikes the handle with short pulses at its blow rate. A
:class:`harmonic.PulseTrain` of half-sine pulses (peak 500 N, 4 ms wide) at blow
rates from 20 to 60 Hz drives the paper's five systems; :func:`harmonic.respond`
gives, in closed form, the mean input power, the power each body segment absorbs,
and the ISO 5349-1 weighted handle acceleration :math:`a_{hw}`.
"""

import matplotlib.pyplot as plt
import numpy as np

import harmonic

rates = np.linspace(20.0, 60.0, 9)
pulses = harmonic.PulseTrain(peak=500.0, rate=rates, width=4e-3)    # one excitation per rate
ds = harmonic.respond("all", pulses)

# %%
# The power the body absorbs leads: per segment, against the blow rate
# --------------------------------------------------------------------
# The absorbed power (the dampers' dissipation, a true energy flow) sums to the
# mean input power exactly; the segments are the paper's three.
segment_names = ds["segment_name"].values if "segment_name" in ds else ds["segment"].values
absorbed = ds.absorbed_segment.squeeze("frequency")                 # (variant, excitation, segment) [W]
balance = float(abs(ds.input_power - ds.absorbed.sum("element")).max())
print(f"max |mean input - sum of absorbed| = {balance:.1e} W")

fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
for variant in ("iso10068-z", "dong2007-v2"):
    parts = absorbed.sel(variant=variant)
    bottom = np.zeros(len(rates))
    ax = axes[0] if variant == "iso10068-z" else axes[1]
    for i, name in enumerate(segment_names):
        values = parts.isel(segment=i).values
        ax.bar(rates, values, width=3.5, bottom=bottom, label=str(name))
        bottom += values
    ax.set_title(f"{variant}: absorbed power per segment")
    ax.set_xlabel("blow rate [Hz]")
    ax.set_ylabel("mean absorbed power [W]")
axes[0].legend(fontsize=8)

# %%
# Weighted acceleration and daily exposure
# ----------------------------------------
# :math:`a_{hw}` is the RMS of the Wh-weighted handle acceleration;
# :math:`A(8) = a_{hw} \sqrt{T / 8\,\mathrm{h}}` for, say, 2 hours a day.
a_hw = ds.a_hw.squeeze("frequency").sel(variant="iso10068-z")
A8 = harmonic.daily_exposure(a_hw, 2.0)
fig, ax = plt.subplots(figsize=(6, 3.2), layout="constrained")
ax.plot(rates, a_hw, "o-", label="a_hw")
ax.plot(rates, A8, "s--", label="A(8), 2 h a day")
ax.axhline(2.5, color="0.5", lw=0.8)
ax.axhline(5.0, color="0.2", lw=0.8)
ax.text(rates[0], 2.6, "EU action value", fontsize=7)
ax.text(rates[0], 5.1, "EU limit value", fontsize=7)
ax.set_xlabel("blow rate [Hz]")
ax.set_ylabel("m/s²")
ax.set_title("iso10068-z: weighted handle acceleration")
ax.legend()
for r, a, e in zip(rates, a_hw.values, np.asarray(A8)):
    print(f"rate {r:4.0f} Hz: a_hw = {a:6.2f} m/s^2, A(8) for 2 h = {e:5.2f} m/s^2")
plt.show()
