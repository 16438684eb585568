"""The one markdown-table builder (practicecli/results/markdown.py)."""

from __future__ import annotations

import pytest

from practicecli.results import markdown


def test_a_table_by_hand():
    got = markdown.table(["method", "seeds", "final"], [["base", 5, -12.5], ["one-step", 3, 10]])
    assert got == (
        "| method | seeds | final |\n"
        "| --- | --- | --- |\n"
        "| base | 5 | -12.5 |\n"
        "| one-step | 3 | 10 |\n"
    )


def test_a_pipe_in_a_cell_cannot_split_it_and_no_rows_is_a_header():
    got = markdown.table(["a", "b"], [["x|y", ""]])
    assert got.splitlines()[2] == "| x\\|y |  |"
    assert markdown.table(["only"], []) == "| only |\n| --- |\n"


def test_a_generated_block_is_replaced_between_its_markers_only():
    text = "a\n<!-- x runs: begin -->\nold\nlines\n<!-- x runs: end -->\nb $1 \\1\n"
    got = markdown.splice(text, "x runs", "\nnew \\1 $1\n")
    assert got == "a\n<!-- x runs: begin -->\nnew \\1 $1\n<!-- x runs: end -->\nb $1 \\1\n"
    assert markdown.splice(got, "x runs", "new \\1 $1") == got  # again: the same
    with pytest.raises(ValueError, match="no '<!-- y: begin -->'"):
        markdown.splice(text, "y", "z")


def test_wall_times_by_hand():
    assert markdown.clock(59.6) == "1 min 00 s" and markdown.clock(2276.3) == "37 min 56 s"
    assert markdown.clock(7500) == "2 h 05 min" and markdown.clock(0) == "0 min 00 s"
