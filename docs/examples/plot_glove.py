"""
A glove between the handle and the palm
=======================================

A glove is a spring and a damper between the handle and the palm, with the tool
mass on the handle. :func:`harmonic.with_glove` adds that layer to a hand-arm model;
the palm/handle transmissibility :math:`TR(f) = A_p / A_h` follows from the
responses, and its Wh-weighted value over a tool spectrum is the figure glove tests
(ISO 10819) report. The glove's stiffness and damping below are illustrative.
"""

import matplotlib.pyplot as plt
import numpy as np

import harmonic

hand = harmonic.load("iso10068-z", tool_mass=0.0)
gloved = harmonic.with_glove(hand, k=2.0e5, c=60.0, mass=0.01)
f = np.geomspace(10.0, 1250.0, 300)
r = harmonic.responses(gloved, f, tool_mass=0.0)
# The handle is point n + 1 and the drive point; the palm is the hand's former drive
# point, so the palm's transmissibility V_p / V_h is TR(f).
tr = r.transmissibility.sel(point=hand.drive_index + 1)

fig, ax = plt.subplots(figsize=(6, 3.4), layout="constrained")
ax.semilogx(f, np.abs(tr).squeeze())
ax.axhline(1.0, color="0.5", lw=0.8)
ax.axvspan(31.5, 200, color="0.93", label="ISO 10819 M")
ax.axvspan(200, 1250, color="0.85", label="ISO 10819 H")
ax.set_xlabel("frequency [Hz]")
ax.set_ylabel("|TR| palm / handle")
ax.legend()

for spectrum in ("M", "H"):
    print(f"weighted transmissibility over the flat {spectrum} band:",
          harmonic.glove_transmissibility(gloved, spectrum))
plt.show()
