"""`practice report --html`: one self-contained page, rendered in a real headless browser
(Debian's chromium through chromedriver; `.ci/run` installs them)."""

from __future__ import annotations

import re

import pytest
from test_report import maze

from practicecli.look import html_report
from practicecli.results import store
from practicecli.thesis import report


@pytest.fixture
def claim1_store(tmp_path):
    """Claim 1 supported on hand-made paper-profile rows (as in test_report): one-step's
    seeds reach the optimum after 30-34 episodes, base's after 100-104."""
    s = store.Store(tmp_path / "r")
    s.ensure_writable()
    maze(s, "maze8", "one-step", [30, 31, 32, 33, 34])
    maze(s, "maze8", "base", [100, 101, 102, 103, 104])
    return s


def test_the_page_says_what_the_markdown_says(claim1_store):
    reading = report.readings.get("careful")
    page = html_report.render(claim1_store, reading=reading, machine={"cpu": "test"})
    claims = report.assess(claim1_store, reading=reading)
    assert claims[0].category == "supported"
    summary = page[page.index('<table id="verdicts">') : page.index("</table>")]
    assert summary.count("<tr>") == 1 + 7  # header + one row per claim
    assert '<span class="badge supported">supported</span>' in summary
    for c in claims:  # every claim's verdict words, escaped, in its section
        assert f'id="claim-{c.claim.number}"' in page
        assert html_report.inline(str(c.verdict)) in page
    # the run inventory: one row, 5 seeds of each method, done
    assert "0, 1, 2, 3, 4" in page and "5 done" in page
    assert ">CPU</th>" in page and "not recorded" in page  # hand-made: no sessions
    # self-contained: no URL to fetch, figures inline
    assert not re.search(r'(src|href)="(https?:)?//', page)
    assert page.count('src="data:image/png;base64,') >= 1  # fig5.5 drawn from the rows


def test_the_inventory_names_every_cpu_a_groups_runs_ran_on():
    def done(seed, *cpus):
        sessions = [{"cpu": c, "started": "t", "wall_s_before": 0.0, "wall_s": 60.0} for c in cpus]
        return store.Manifest(
            run_id=f"maze8-base-h-s{seed}", env="maze8", method="base", config_hash="h",
            seed=seed, status="done", profile="paper", wall_s=60.0 * len(cpus),
            sessions=sessions, git_commit="633857c43eb0",
        )  # fmt: skip

    amd, xeon = "AMD EPYC (AVX2)", "Intel Xeon (AVX2, AVX-512, AMX)"
    (row,) = html_report.inventory_rows([done(0, xeon), done(1, amd, xeon), done(2, amd)])
    assert row[4:] == ["0, 1, 2", "3 done", "60 s median, 4 min in all", f"{xeon}; {amd}",
                       "633857c"]  # fmt: skip


def test_the_why_column_gives_the_caveats_and_keeps_the_lean():
    from practicecli.thesis.claims import CLAIMS, ClaimResult, Outcome, Verdict

    def why(verdict):
        return html_report._reason(ClaimResult(CLAIMS[6], "", "", Outcome([], verdict)))

    nested = Verdict("inconclusive", ("runs/x-s0: snapshot a.pt is missing (rerun the run)",))
    assert why(nested) == "runs/x-s0: snapshot a.pt is missing (rerun the run)"
    assert why(Verdict("inconclusive", ("only 2 seeds", "shrunk profile `quick`"))) == (
        "only 2 seeds, shrunk profile `quick`"
    )
    lean = Verdict("inconclusive", ("only 2 seeds",), lean=Verdict("supported"))
    assert why(lean) == "(only 2 seeds); the numbers lean: supported"
    parts = Verdict("not supported", parts=(("maze8", "not supported"),))
    assert why(parts) == "maze8: not supported"
    infeasible = Verdict("infeasible", lean=lean, infeasible=("under reading literal (x)",))
    assert why(infeasible) == (
        "under reading literal (x); inconclusive (only 2 seeds); the numbers lean: supported"
    )


def test_inline_markdown_is_escaped_then_marked_up():
    assert html_report.inline("a <b> & `x<y` **bold**") == (
        "a &lt;b&gt; &amp; <code>x&lt;y</code> <strong>bold</strong>"
    )


def test_a_cut_keeps_the_command_whole_and_never_leaves_code_open():
    """The verdict table's cells are bounded; a command at the end survives the cut."""
    from practicecli.look.html_report import _short

    long = ("runs missing: breakout/base, breakout/one-step, breakout/iterative, "
            "freeway/one-step, freeway/iterative; make them with "
            "`practice run fig5.12 --seeds 5 --profile quick`")  # fmt: skip
    assert _short(long, 130) == (
        "runs missing: breakout/base, breakout/one-step, breakout/iterative, … "
        "`practice run fig5.12 --seeds 5 --profile quick`"
    )
    assert _short("abc `def ghi jkl` mno pqr stu", 12) == "abc …"  # not "abc `def …"
    assert _short("short enough", 12) == "short enough"
