"""``harmonic bench``: the sections' common interface, and a quick run on tiny sizes that writes every section."""

from __future__ import annotations

import importlib
import inspect

import pytest

from validation import benchmark


@pytest.mark.parametrize("name", benchmark.SECTIONS)
def test_every_section_has_the_interface(name):
    module = importlib.import_module(name)
    params = inspect.signature(module.run).parameters
    assert params["quick"].kind is inspect.Parameter.KEYWORD_ONLY
    assert all(p.default is not inspect.Parameter.empty for k, p in params.items() if k != "quick")
    assert list(inspect.signature(module.render).parameters) == ["result"]
    assert set(module.SIZES) == {"full", "quick"} and set(module.TINY) == set(module.SIZES["quick"])
    assert module.__all__ and module.TITLE


def test_bench_help(capsys):
    assert benchmark.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "harmonic bench" in out and "--quick" in out and "writes nothing" in out


def test_a_quick_run_on_tiny_sizes_writes_a_report_with_every_section(monkeypatch, tmp_path, capsys):
    """Every section runs for real (tiny sizes, no cluster, no time-domain run) and renders into one report."""
    pytest.importorskip("control")
    modules = [importlib.import_module(name) for name in benchmark.SECTIONS]
    for module in modules:
        monkeypatch.setitem(module.SIZES, "quick", module.TINY)
    target = tmp_path / "performance.md"
    assert benchmark.main(["--quick", "--repeats", "1", "--out", str(target)]) == 0
    assert capsys.readouterr().out.rstrip().endswith(f"harmonic bench: wrote {target}")
    text = target.read_text()
    headings = [line[3:] for line in text.splitlines() if line.startswith("## ")]
    assert headings == ["Machine", *(m.TITLE for m in modules)]
    assert text.startswith("# Performance\n") and "| load average (1 min) |" in text
    steady = text[text.index("## Steady sweeps"):]
    assert "| 2 | baseline: batched `np.linalg.solve`" in steady and "| 1.00x |" in steady   # the baseline's own ratio
    assert "import harmonic` | " in text and "| none |" in text    # start-up: import harmonic loads none of them
