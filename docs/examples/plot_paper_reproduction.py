"""
Reproducing the paper: Table 5 and the ISO shares at 16 Hz
==========================================================

Dobry & Hermann (2015) compared Dong et al.'s four variants with the ISO 10068 z
model by the relative error of the total power, :math:`|IG - 100\\,\\%|` (eq. 4.8,
their Table 5), at 16, 30, 60 and 90 Hz, under a 200 N sine on a 6 kg tool. Their
numbers are RMS values over 300 s from rest. Here both measures are computed in
closed form: the 300 s window from rest (the paper's protocol) and the steady state.
"""

# %%
# The two measures
# ----------------
# ``window=300.0`` is the paper's 300 s from rest; the default is the steady state.
import matplotlib.pyplot as plt
import numpy as np

import harmonic

f = harmonic.PAPER_FREQUENCIES                        # 16, 30, 60, 90 Hz
window = harmonic.sweep("all", f, window=300.0)       # the paper's protocol
steady = harmonic.sweep("all", f)                     # one period of the periodic response

err_window = harmonic.compare(window).relative_error  # |IG - 100| [%], eq. 4.8
err_steady = harmonic.compare(steady).relative_error

# %%
# Table 5, side by side
# ---------------------
# The paper's printed values (rounded to whole percent) are the reference we compare
# with; nothing below is fitted to them.
paper = {"dong2007-v2": [2, 47, 14, 2], "dong2007-v3": [22, 78, 31, 12],
         "dong2007-v1": [43, 101, 36, 16], "dong2007-v4": [40, 104, 45, 20]}

print("variant       f [Hz]  paper  300 s window  steady")
for variant, row in paper.items():
    for fi, p in zip(f, row):
        w = float(err_window.sel(variant=variant, frequency=fi))
        s = float(err_steady.sel(variant=variant, frequency=fi))
        print(f"{variant:12s} {fi:7.0f} {p:6d} {w:13.1f} {s:7.1f}")

gap = max(abs(float(err_window.sel(variant=v, frequency=fi)) - p)
          for v, row in paper.items() for fi, p in zip(f, row))
print(f"largest gap between the 300 s window and the paper: {gap:.2f} percentage points")

# %%
# The window from rest reproduces every cell of Table 5 to the paper's rounding;
# the steady state does not, because the paper's numbers contain the start-up
# transient of the low, lightly damped modes.
fig, axes = plt.subplots(1, 4, figsize=(11, 3.2), sharey=True, layout="constrained")
x = np.arange(len(f))
for ax, (variant, row) in zip(axes, paper.items()):
    ax.bar(x - 0.27, row, 0.27, label="paper (Table 5)", color="0.6")
    ax.bar(x, err_window.sel(variant=variant).values, 0.27, label="300 s from rest")
    ax.bar(x + 0.27, err_steady.sel(variant=variant).values, 0.27, label="steady state")
    ax.set_xticks(x, [f"{fi:g}" for fi in f])
    ax.set_xlabel("f [Hz]")
    ax.set_title(variant)
axes[0].set_ylabel("|IG - 100| [%]")
axes[0].legend(fontsize=7)

# %%
# The ISO 10068 shares at 16 Hz (Fig. 5a)
# ---------------------------------------
# The paper reads about 40 / 34 / 26 % on the shoulder-arm, elbow-forearm-wrist and
# hand-tool points of the ISO model at 16 Hz (eq. 4.9).
share = harmonic.compare(window).segment_share.sel(variant="iso10068-z", frequency=16.0)
share_steady = harmonic.compare(steady).segment_share.sel(variant="iso10068-z", frequency=16.0)
print("segment shares at 16 Hz, 300 s window:", share.values.round(1))
print("segment shares at 16 Hz, steady state:", share_steady.values.round(1))

fig, ax = plt.subplots(figsize=(5, 3), layout="constrained")
labels = [str(s) for s in share[share.dims[-1]].values] if share.dims else ["1", "2", "3"]
ax.bar(np.arange(3) - 0.2, share.values, 0.4, label="300 s from rest")
ax.bar(np.arange(3) + 0.2, share_steady.values, 0.4, label="steady state")
ax.set_xticks(np.arange(3), labels)
ax.set_ylabel("share of the total power [%]")
ax.set_title("ISO 10068 z at 16 Hz (eq. 4.9)")
ax.legend()
plt.show()
