"""``import harmonic`` stays light: no matplotlib, scipy.integrate, dask or numba (checked in a fresh interpreter)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("matplotlib", "scipy.integrate", "dask", "distributed", "numba")


def loaded_after(statement: str) -> list[str]:
    """Heavy modules in sys.modules after running ``statement`` in a new interpreter."""
    code = (f"import json, sys\n{statement}\n"
            f"print(json.dumps(sorted(m for m in sys.modules if any(m == h or m.startswith(h + '.') for h in {HEAVY!r}))))")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_import_harmonic_loads_no_heavy_modules():
    assert loaded_after("import harmonic; harmonic.sweep") == []


def test_the_kernels_load_no_heavy_modules():
    assert loaded_after("import harmonic.engine.steady, harmonic.engine.products, harmonic.engine.elimination, harmonic.engine.window") == []


@pytest.mark.skipif(not (ROOT / "harmonic" / "cli.py").exists(), reason="harmonic/cli.py not written yet")
def test_cli_imports_light_and_prints_help():
    assert loaded_after("import harmonic.cli") == []
    done = subprocess.run([sys.executable, "-m", "harmonic.cli", "--help"], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "usage" in done.stdout.lower()


def test_bench_help_and_the_report_keeps_the_design_studies_section(tmp_path, capsys):
    """``harmonic bench --help`` works; rewriting the report keeps everything from the dask heading on."""
    from validation.benchmark import DESIGN_HEADING, PLACEHOLDER, main, write_report

    assert main(["--help"]) == 0 and "harmonic bench" in capsys.readouterr().out
    report = tmp_path / "performance.md"
    write_report("# Performance\n\nfirst\n", report)
    assert report.read_text().endswith(f"{DESIGN_HEADING}\n\n{PLACEHOLDER}")
    report.write_text(report.read_text().replace(PLACEHOLDER, "| study | 1.0 s |\n"))
    write_report("# Performance\n\nsecond\n", report)
    text = report.read_text()
    assert "second" in text and "first" not in text and text.endswith(f"{DESIGN_HEADING}\n\n| study | 1.0 s |\n")
