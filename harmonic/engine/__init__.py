"""The engine room: arrays in, arrays out (no xarray here).

- :mod:`~harmonic.engine.steady`: complex amplitudes ``Z[..., f, point]`` of the
  steady harmonic response, one entry point (:func:`~harmonic.engine.steady.displacement`)
  with the numpy elimination (:mod:`~harmonic.engine.elimination`) and the compiled
  kernel (:mod:`~harmonic.engine.compiled`) behind it;
- :mod:`~harmonic.engine.products`: means and RMS of products of harmonic signals;
- :mod:`~harmonic.engine.window`: exact integrals over a finite window from rest.

Data flows down: nothing here imports from the rest of :mod:`harmonic` except
:mod:`harmonic.errors`.
"""

from .products import KINDS, product_mean, product_rms, steady_powers, total_and_share
from .steady import displacement, dynamic_stiffness, reference_displacement, steady_response

__all__ = ["KINDS", "product_mean", "product_rms", "steady_powers", "total_and_share",
           "displacement", "dynamic_stiffness", "reference_displacement", "steady_response"]
