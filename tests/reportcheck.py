"""Compare a committed report with the one the code renders now, number by number.

A committed report was computed on another CPU: its last bits are not ours (another SIMD path,
another BLAS kernel, another thread count sums in another order). So the text between the
numbers must match exactly, and each number must match to the precision it is printed with.

Why one unit of the last printed digit: the committed cell ``c`` is ``x0`` rounded to a step
``u`` (``0.5842`` has ``u = 1e-4``), the fresh cell ``r`` is ``x1`` rounded to the same step, and
``|x1 - x0| <= RTOL |x|`` (the two machines' round-off). If a rounding midpoint lies between
``x0`` and ``x1`` the two cells differ by one step, never more, so ``|c - r| <= u + RTOL |x|``.
A cell that changed by more than one step (a stale report, a changed formula) fails, and so
does any change of the words, the layout or the number of cells.

RTOL is 1e-12: every number in the reports is a closed form evaluated to 1e-13 or better
(solves of systems of at most 20 points with condition numbers below 1e3, sums of at most a few
thousand positive terms, the spectral integrals' documented 1e-11 only bounds the printed
``integration error`` column, which the generators print as ``< 1e-12`` below that floor).
"""

from __future__ import annotations

import math
import re

__all__ = ["NUMBER", "RTOL", "assert_numbers_match", "committed_block"]

#: A decimal number as the generators print it (``12``, ``-0.5842``, ``1.2e-04``, ``1,000``).
NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:,\d{3})*(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w.])")
RTOL = 1e-12


def _value_and_step(token: str) -> tuple[float, float]:
    """The number a token prints and one unit of its last printed digit."""
    plain = token.replace(",", "")
    mantissa, _, exponent = plain.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return float(plain), 10.0 ** (int(exponent or 0) - decimals)


def assert_numbers_match(committed: str, fresh: str, *, name: str, rtol: float = RTOL) -> None:
    """Fail unless ``committed`` and ``fresh`` have the same words and their numbers agree.

    Each pair of numbers must be equal as text, or differ by at most one unit of the coarser
    last printed digit plus ``rtol`` times their size (see the module docstring).
    """
    words_c, words_f = NUMBER.split(committed), NUMBER.split(fresh)
    nums_c, nums_f = NUMBER.findall(committed), NUMBER.findall(fresh)
    hint = f"{name} is stale: regenerate it"
    for i, (a, b) in enumerate(zip(words_c, words_f)):
        assert a == b, f"{hint} (text differs after number {i}: {a!r} against {b!r} now)"
    assert len(words_c) == len(words_f) and len(nums_c) == len(nums_f), f"{hint} (number of cells differs)"
    for c, r in zip(nums_c, nums_f):
        if c == r:
            continue
        (x, u), (y, v) = _value_and_step(c), _value_and_step(r)
        allowed = max(u, v) * (1 + 1e-9) + rtol * max(abs(x), abs(y))
        assert math.isfinite(x) and abs(x - y) <= allowed, f"{hint} ({c} committed, {r} now)"


def committed_block(committed: str, fresh: str) -> str:
    """The lines of ``committed`` that correspond to ``fresh``, a block of it (same first line, same length)."""
    lines = fresh.splitlines()
    text = committed.splitlines()
    assert lines and lines[0] in text, f"the block starting {lines[:1]!r} is not in the committed report"
    start = text.index(lines[0])
    return "\n".join(text[start:start + len(lines)]) + ("\n" if fresh.endswith("\n") else "")
