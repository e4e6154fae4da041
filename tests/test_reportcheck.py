"""The committed-report comparison itself: passes a rounding flip, fails a stale cell or changed words."""

import pytest
from reportcheck import assert_numbers_match, committed_block

FRESH = "| v1 | 0.5842 | 1.2e-04 | 19 | < 1e-12 |\n| iso10068-z | 1,000 | 85.0 |\n"


@pytest.mark.parametrize("committed", [
    FRESH,
    FRESH.replace("0.5842", "0.5843"),            # x within round-off of 0.58425: rounds either way
    FRESH.replace("1.2e-04", "1.1e-04"),
    FRESH.replace("85.0", "84.9"),
    FRESH.replace("19 ", "20 "),
])
def test_a_flip_of_the_last_printed_digit_passes(committed):
    assert_numbers_match(committed, FRESH, name="r")


@pytest.mark.parametrize("committed", [
    FRESH.replace("0.5842", "0.5844"),            # two units: the report is stale
    FRESH.replace("85.0", "85.2"),
    FRESH.replace("1.2e-04", "1.2e-05"),
    FRESH.replace("< 1e-12", "3e-16"),            # round-off printed as digits
    FRESH.replace("iso10068-z", "iso10068-y"),
    FRESH.replace("| 85.0 |", "| 85.0 | 1 |"),
])
def test_a_stale_cell_or_changed_words_fail(committed):
    with pytest.raises(AssertionError, match="is stale"):
        assert_numbers_match(committed, FRESH, name="r")


def test_the_committed_block_is_found_by_its_first_line():
    text = "# title\n\nwords\n" + FRESH + "more\n"
    assert committed_block(text, FRESH) == FRESH
