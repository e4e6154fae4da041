"""
Where the power goes: absorbed power against the paper's bookkeeping
====================================================================

The paper's diagonal "powers" (eq. 4.2-4.7) are terms of each point's energy
equation, not energy flows: the exchange terms with the neighbouring points cancel
much of them. The power the body really absorbs is the dampers' dissipation, which
sums to the mean input power exactly. The two measures tell different stories about
*where* the vibration acts; here both are drawn per body segment for ISO 10068 z and
Dong V2 under the paper's 200 N sine on a 6 kg tool.
"""

import matplotlib.pyplot as plt
import numpy as np

import harmonic

f = np.geomspace(10.0, 500.0, 120)                     # ISO 10068's range
r = harmonic.responses(["iso10068-z", "dong2007-v2"], f)
s = harmonic.sweep(["iso10068-z", "dong2007-v2"], f)

# %%
# The balance: the absorbed power sums to the input power
# -------------------------------------------------------
gap = float(abs(r.input_power - r.absorbed.sum("element")).max() / r.input_power.max())
print(f"max |input - sum absorbed| / max input = {gap:.1e}")

# %%
# Shares per segment, both measures
# ---------------------------------
# The sweep's ``share`` is per point (eq. 4.9); each point belongs to a segment
# (``point_segment`` or, in older files, ``segment`` on (variant, point)).
point_segment = s["point_segment"] if "point_segment" in s.coords else s["segment"]
names = list(r.segment.values) if r.segment.ndim == 1 else list(r["segment_name"].values)
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True, layout="constrained")
for ax, variant in zip(axes, s.variant.values):
    absorbed = r.absorbed_segment.sel(variant=variant)
    total = absorbed.sum(absorbed.dims[-1])
    for i, name in enumerate(names):
        line, = ax.semilogx(f, 100 * absorbed.isel({absorbed.dims[-1]: i}) / total, label=f"{name}, absorbed")
        on = (point_segment.sel(variant=variant) == name).values
        book = s.share.sel(variant=variant).isel(point=np.flatnonzero(on)).sum("point")
        ax.semilogx(f, book, "--", color=line.get_color(), label=f"{name}, paper's share (eq. 4.9)")
    ax.set_title(variant)
    ax.set_xlabel("frequency [Hz]")
axes[0].set_ylabel("share [%]")
axes[0].legend(fontsize=7)

# %%
# At 16 Hz on Dong V2 the paper's bookkeeping puts most of the power on the hand,
# while the elbow-forearm-wrist absorbs a large part of it.
at = r.absorbed_segment.sel(variant="dong2007-v2").sel(frequency=16.0, method="nearest")
share = s.share.sel(variant="dong2007-v2").sel(frequency=16.0, method="nearest")
seg = point_segment.sel(variant="dong2007-v2").values
for i, name in enumerate(names):
    print(f"{name:20s} absorbed {100 * float(at[i] / at.sum()):5.1f} %   "
          f"paper's share {float(share.values[seg == name].sum()):5.1f} %")
plt.show()
