"""
Driving-point impedance: Dong et al.'s variants against the ISO 10068 model
===========================================================================

ISO 10068 defines its hand-arm models by the mechanical impedance at the driving
point, :math:`Z_m = F / V_d`, over 10-500 Hz, without a tool. Here the impedance
of the ISO 10068 z model is set against the four Dong et al. (2007) variants, all
with ``tool_mass=0`` (the measurement set-up), at the one-third-octave centres and
on a dense grid.
"""

import matplotlib.pyplot as plt
import numpy as np

import harmonic

f = np.geomspace(5.0, 1000.0, 300)
ds = harmonic.responses("all", f, tool_mass=0.0)
Z = ds.impedance                                   # complex, N s/m

# %%
# Modulus and phase
# -----------------
fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, layout="constrained")
for variant in ds.variant.values:
    z = Z.sel(variant=variant)
    style = {"color": "k", "lw": 2.5} if variant == harmonic.REFERENCE else {"lw": 1.2}
    ax1.loglog(f, np.abs(z), label=variant, **style)
    ax2.semilogx(f, np.degrees(np.angle(z)), **style)
for ax in (ax1, ax2):
    ax.axvspan(10.0, 500.0, color="0.92", zorder=0)
ax1.set_ylabel("|Z| [N s/m]")
ax2.set_ylabel("phase [deg]")
ax2.set_xlabel("frequency [Hz]")
ax1.legend(fontsize=8)
ax1.set_title("driving-point impedance, no tool (shaded: ISO 10068's 10-500 Hz)")

# %%
# At the one-third-octave centres
# -------------------------------
# The nominal centres of ISO 266 from 10 to 500 Hz, as ``harmonic impedance`` prints
# them, and the RMS difference of each variant from ISO 10068 z in dB over the band.
centres = np.array([10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500])
third = harmonic.responses("all", centres, tool_mass=0.0).impedance
ref = np.abs(third.sel(variant=harmonic.REFERENCE))
for variant in third.variant.values:
    db = 20 * np.log10(np.abs(third.sel(variant=variant)) / ref)
    print(f"{variant:12s} |Z| at 16 Hz = {float(np.abs(third.sel(variant=variant, frequency=16.0))):7.1f} N s/m,"
          f" RMS difference from ISO 10068 z over 10-500 Hz = {float(np.sqrt((db**2).mean())):5.2f} dB")
plt.show()
