"""A large CSV read in pieces: blocks of whole lines, the reader thread, the length learnt by a pass."""

import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic.errors import HarmonicError
from harmonic.recordfiles import _count_rows, _text_blocks
from harmonic.recording import Recording


def _csv(path, n=3000, rate=3000.0, names=("time", "x", "y", "z"), seed=2, trailer=""):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    x = rng.standard_normal((len(names) - 1, n))
    rows = "".join(",".join(repr(float(v)) for v in row) + "\n" for row in np.column_stack([t, x.T]))
    path.write_text(",".join(names) + "\n" + rows + trailer)
    return x


@settings(max_examples=40, deadline=None)
@given(lines=st.lists(st.text(alphabet="0123456789.,-", max_size=40), max_size=30),
       end=st.sampled_from(["", "\n", "\n\n", "\r\n"]), step=st.integers(1, 200))
def test_text_blocks_are_whole_lines_that_rebuild_the_file(tmp_path_factory, lines, end, step):
    body = ("\n".join(lines) + end).encode()
    p = tmp_path_factory.mktemp("b") / "t.csv"
    p.write_bytes(b"h\n" + body)
    with open(p, "rb") as fh:
        fh.readline()
        blocks = list(_text_blocks(fh, step))
    assert b"".join(blocks) == body.rstrip(b" \t\r\n")         # blank lines at the end left out
    assert all(b.endswith(b"\n") for b in blocks[:-1])


def test_a_line_longer_than_the_window_stays_whole(tmp_path):
    long = b"1," + b"2" * 200_000 + b"\n"
    p = tmp_path / "long.csv"
    p.write_bytes(b"h\n" + b"0,1\n" * 10 + long + b"3,4\n")
    with open(p, "rb") as fh:
        fh.readline()
        blocks = list(_text_blocks(fh, 8))
    assert any(b.startswith(long) or b.endswith(long) or b == long for b in blocks)
    assert b"".join(blocks) == b"0,1\n" * 10 + long + b"3,4\n"[:-1]


def test_the_length_is_learnt_by_the_first_pass_and_equals_the_count(tmp_path):
    p = tmp_path / "r.csv"
    x = _csv(p, trailer="\n\n")
    lazy = Recording.read(p, memory=100)
    assert lazy.source._n is None                           # opening read the header and the first rows only
    got = np.concatenate(list(lazy.pieces(700)), axis=1)
    assert lazy.source._n == 3000 == _count_rows(p) and lazy.shape == (3, 3000)
    np.testing.assert_array_equal(got, x)
    assert Recording.read(p, memory=100).shape == (3, 3000)  # asked before a pass: counted


def test_pieces_of_chosen_columns_with_a_given_rate_and_scale_equal_the_whole_read(tmp_path):
    p = tmp_path / "r.csv"
    _csv(p, names=("time", "a", "label", "b"))
    kw = dict(rate=3000.0, columns=["b", "a"], scale=0.5)
    lazy, whole = Recording.read(p, memory=100, **kw), Recording.read(p, **kw)
    assert not lazy.in_memory and whole.in_memory and lazy.axes == whole.axes == ("b", "a")
    np.testing.assert_array_equal(np.concatenate(list(lazy.pieces(999)), axis=1), whole.values())


def test_leaving_a_pass_early_stops_the_reader_thread(tmp_path):
    p = tmp_path / "r.csv"
    _csv(p, n=20_000)
    lazy = Recording.read(p, memory=100)
    it = lazy.pieces(100)
    next(it)
    it.close()
    readers = [t for t in threading.enumerate() if t.name == "harmonic-csv-reader"]
    for t in readers:
        t.join(timeout=30)
    assert not any(t.is_alive() for t in readers)


def test_a_bad_value_deep_in_the_file_is_one_line_from_the_pass(tmp_path, monkeypatch):
    import harmonic.recordfiles as rf

    monkeypatch.setattr(rf, "_HEAD", 100)                    # opening parses the first 100 rows
    p = tmp_path / "bad.csv"
    _csv(p, n=5000)
    lines = p.read_text().splitlines(keepends=True)
    head, rest = lines[4500].split(",", 1)
    lines[4500] = head + ",x1," + rest.split(",", 1)[1]
    p.write_text("".join(lines))
    lazy = Recording.read(p, memory=100)
    with pytest.raises(HarmonicError, match=r"^bad.csv: cannot read the values .*'x'") as e:
        harmonic.exposure(lazy, durations=1.0, spectra=False)
    assert "\n" not in str(e.value)


def test_a_too_short_file_backed_record_is_refused_after_its_pass(tmp_path):
    p = tmp_path / "short.csv"
    _csv(p, n=1500)                                           # 0.5 s < 0.687 s
    with pytest.raises(HarmonicError, match=r"0.5 s is too short for the 6.3 Hz band"):
        harmonic.exposure(Recording.read(p, memory=100), durations=1.0)
