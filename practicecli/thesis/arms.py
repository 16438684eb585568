"""The report's sections on the project's own arms (not claims of the thesis): the
attribution arm on 8x8 (`one-step-locked`, rule in :mod:`practicecli.thesis.attribution`)
judged on a store's paper runs, and the note a claim comparing iterative with one-step
gets from it."""

from __future__ import annotations

from practicecli.results import store
from practicecli.thesis import analysis, attribution, experiments
from practicecli.thesis.claims import MIN_SEEDS, Claim
from practicecli.thesis.judging import describe, judge_comparison, n_seeds


def attribution_note(claim: Claim, results: store.Store) -> list[str]:
    """Where a claim compares iterative with one-step on the arm's maze: what the arm
    attributes iterative's gain to (its own section gives the numbers)."""
    c = attribution.SAME
    if not any((x.env, x.a, x.b) == (c.env, "iterative", "one-step") for x in claim.comparisons):
        return []
    j = attribution_judged(results)
    if j is None:
        return [
            f"- {c.env}: what iterative's difference from one-step is, the attribution arm "
            f"(`one-step-locked`, at the {attribution.PROFILE} profile), is not judged here: "
            "its section says which runs it needs"
        ]
    return [
        f"- {c.env}: what iterative's difference from one-step is (the attribution arm, "
        f"`one-step-locked`, see its section): **{j[0]}**"
    ]


def attribution_judged(results: store.Store) -> tuple[str, list[str]] | None:
    """(verdict, lines) of the arm on ``results``' paper runs, or None without them."""
    fig = experiments.get_figure(attribution.FIGURE)
    fr = analysis.load_figure_runs(results, fig, attribution.PROFILE)
    if fr.missing:
        return None
    lines, verdicts = [], {}
    for name, c in (("L", attribution.LOCK), ("E", attribution.SAME), ("I", attribution.ITER)):
        j = judge_comparison(c, fr.runs[(attribution.ENV, c.a)], fr.runs[(attribution.ENV, c.b)])
        verdicts[name] = j.verdict
        lines.append(f"{name}: " + describe(j)[2:])
    lines.append(f"made on: {analysis.devices_words(list(fr.runs.values()))}")
    verdict = attribution.attribute(verdicts["L"], verdicts["E"], verdicts["I"])
    seeds = min(len(r.seeds) for r in fr.runs.values())
    if seeds < MIN_SEEDS:
        verdict = f"inconclusive (only {n_seeds(seeds)}); the numbers lean: {verdict}"
    elif verdict == "not attributed":
        verdict = "not attributed (inconclusive)"
    return verdict, lines


def attribution_lines(results: store.Store) -> list[str]:
    """The report's section on the arm (markdown lines)."""
    out = [
        "## The attribution arm on 8x8 (the project's, not a claim of the thesis)",
        "",
        f"> {attribution.QUESTION}",
        "",
        "Rule (declared before the runs, `practicecli/thesis/attribution.py`): "
        f"{attribution.RULE}.",
        "",
    ]
    j = attribution_judged(results)
    if j is None:
        return [
            *out,
            "- runs missing: make them with `practice run arm.locked --method "
            "one-step-locked --seeds 5` (one-step and iterative at paper are fig5.10's)",
            "",
        ]
    verdict, judged_lines = j
    return [*out, *(f"- {ln}" for ln in judged_lines), f"- **Attribution: {verdict}**", ""]
