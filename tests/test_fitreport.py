"""The fitting report's sections render the numbers they are given (the full run: python -m harmonic.reports.fitting)."""

from __future__ import annotations

import numpy as np

from harmonic.reports.fitting import _coverage_section, _recovery_section


def test_recovery_table_has_a_row_per_model_and_states_the_worst():
    rows = [{"model": "iso10068-z", "free": 9, "curves": 1, "local_ok": 5, "trials": 5, "local_worst": 3e-14,
             "scipy_ok": 4, "multi_worst": 2e-14, "seconds": 0.2},
            {"model": "iso10068-x", "free": 9, "curves": 1, "local_ok": 2, "trials": 5, "local_worst": 0.89,
             "scipy_ok": 0, "multi_worst": 5e-10, "seconds": 1.0}]
    text = "\n".join(_recovery_section(rows))
    assert "| `iso10068-x` | 9 | 1 | 2 of 5 | 8.9e-01 | 0 of 5 | **5.0e-10** | 1.00 |" in text
    assert "to 5.0e-10 at worst" in text


def test_coverage_table_prints_percentages():
    run = {"free": ["a", "b"], "replicas": 200, "level": 0.03, "inside": np.array([0.68, 0.7]), "all": 0.69,
           "relative_stderr": np.array([0.05, 0.5]), "seconds": 1.0}
    text = "\n".join(_coverage_section([run]))
    assert "**3 % noise, 2 free parameters, 200 replicas** (1.0 s): all parameters together 69.0 %." in text
    assert "| within 1 sigma | 68.0 % | 70.0 % |" in text and "| median stderr / value | 5.0 % | 50.0 % |" in text
