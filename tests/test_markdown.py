"""The one markdown-table builder (practicecli/results/markdown.py)."""

from __future__ import annotations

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
