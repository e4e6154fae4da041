"""
A design study: how heavy should the tool be?
=============================================

:func:`harmonic.study` makes any model parameter an axis of the result, in one
vectorised call. Here the tool mass varies from 1 to 12 kg on the paper's five
systems at its four frequencies, under the paper's 200 N sine, and under a
prescribed handle acceleration, where a heavier tool needs a larger force.
"""

import matplotlib.pyplot as plt
import numpy as np

import harmonic

masses = np.linspace(1.0, 12.0, 23)
ds = harmonic.study("all", harmonic.PAPER_FREQUENCIES, vary={"tool_mass": masses})
print(dict(ds.total.sizes))

# %%
# Total RMS power against the tool mass
# -------------------------------------
fig, axes = plt.subplots(1, 4, figsize=(12, 3.2), sharex=True, layout="constrained")
for ax, f in zip(axes, harmonic.PAPER_FREQUENCIES):
    for variant in ds.variant.values:
        ax.semilogy(masses, ds.total.sel(variant=variant, frequency=f), label=variant)
    ax.set_title(f"{f:g} Hz")
    ax.set_xlabel("tool mass [kg]")
axes[0].set_ylabel("total RMS power [W]")
axes[0].legend(fontsize=7)

# %%
# Which variant stays closest to ISO 10068 z?
# -------------------------------------------
# :func:`harmonic.compare` works on every slice of the study.
for m in (2.0, 6.0, 12.0):
    err = harmonic.compare(ds.sel(tool_mass=m, method="nearest")).relative_error
    best = err.drop_sel(variant=harmonic.REFERENCE).idxmin("variant").values
    print(f"tool mass {m:4.1f} kg: closest variant per frequency {list(best)}")

# %%
# Under a prescribed handle acceleration
# --------------------------------------
# With the handle's acceleration amplitude fixed (10 m/s²), the force needed grows
# with the tool's mass, and so does every power.
acc = harmonic.study("dong2007-v2", harmonic.PAPER_FREQUENCIES, vary={"tool_mass": masses}, acceleration=10.0)
fig, ax = plt.subplots(figsize=(6, 3.2), layout="constrained")
for f in harmonic.PAPER_FREQUENCIES:
    ax.semilogy(masses, acc.total.sel(variant="dong2007-v2", frequency=f), label=f"{f:g} Hz")
ax.set_xlabel("tool mass [kg]")
ax.set_ylabel("total RMS power [W]")
ax.set_title("dong2007-v2, handle acceleration 10 m/s² (peak)")
ax.legend()
plt.show()
