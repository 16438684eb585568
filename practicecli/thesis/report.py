"""`practice report`: the thesis's claims, our numbers, and a verdict for each.

Every claim's rule is data (``CLAIMS``), declared before the runs it judges and
printed in the report. A claim is a list of comparisons ``a RELATION b`` of one
per-seed metric; each is judged on the 95% bootstrap interval of the difference
(statistic of a minus statistic of b, seeds resampled within each method):

- ``less``: supported if the whole interval is below 0, not supported if it is above
  0, else inconclusive; ``greater`` the other way round;
- ``equal`` ("comparable", "matches") needs positive evidence: supported if the whole
  interval lies inside the declared margin, not supported if it lies wholly outside,
  else inconclusive. Overlap alone is absence of evidence, not evidence of equality.

A claim is supported if all its comparisons are, not supported if any is not, else
inconclusive; then caveats (fewer than ``MIN_SEEDS`` seeds, a shrunk profile) make it
inconclusive, saying which way the numbers lean; a thesis number the oracle rules out
under the reading is said first ("infeasible under reading R").
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from practicecli.envs import registry
from practicecli.errors import PracticeError
from practicecli.results import markdown, stats, store
from practicecli.specs import readings
from practicecli.specs.profiles import resolve
from practicecli.specs.readings import Reading
from practicecli.thesis import analysis, arms, atari100k, experiments, oracle
from practicecli.thesis.claims import (
    CLAIM7_RULE,
    CLAIMS,
    METRIC_WORDS,
    MIN_SEEDS,
    THESIS_MAZE_NUMBERS,
    Claim,
    ClaimResult,
    Outcome,
    Verdict,
)
from practicecli.thesis.judging import (
    caveated,
    claim7_combined,
    claim7_verdict,
    combine,
    convergence_level,
    describe,
    fmt,
    judge_comparison,
    n_seeds,
    per_seed_stay,
)

# -- wording -------------------------------------------------------------------------------


def _fmt_first(episode: int | None) -> str:
    return "never (within the budget)" if episode is None else f"{episode} episodes"


def _infeasible(claim: Claim, reading: Reading) -> tuple[str, ...]:
    """'under reading R (...)', once per thesis number of the claim that even the optimal
    policy, acting under the reading's ε at the paper budgets, reaches later than the
    thesis says a method did (the verdict is then infeasible); () otherwise."""
    out = []
    for number, env, episodes, words in THESIS_MAZE_NUMBERS:
        if number != claim.number:
            continue
        first = oracle.oracle_for(resolve(env, "base", "paper", None, reading))
        reached = first.first_threshold_episode
        if reached is None or reached > episodes:
            out.append(
                f"under reading {reading.name} (the thesis: {words}; the optimal "
                f"policy under this ε first reaches 0 after {_fmt_first(reached)})"
            )
    return tuple(out)


def feasible(reading: Reading) -> bool:
    """Whether every thesis maze number is reachable by the oracle under ``reading``."""
    return all(not _infeasible(c, reading) for c in CLAIMS)


def _missing(fr: analysis.FigureRuns, found: bool, needed: set[tuple[str, str]]) -> Outcome | None:
    """Inconclusive where some of ``fr``'s runs are missing (``found``: some of the rule's
    are there), naming too the rule's pairs short of ``MIN_SEEDS`` seeds; else None."""
    if not fr.missing:
        return None
    which = ", ".join(f"{e}/{m}" for e, m in fr.missing)
    why = f"runs missing: {which}; make them with {analysis.missing_commands(fr)}"
    if short := [(k, r) for k, r in fr.runs.items() if k in needed and len(r.seeds) < MIN_SEEDS]:
        few = ", ".join(f"{e}/{m} ({len(r.seeds)} of {MIN_SEEDS})" for (e, m), r in short)
        why += f"; fewer than {MIN_SEEDS} seeds so far: {few}"
    verdict = Verdict("inconclusive", caveats=(why,), runs_missing=True, runs_found=found)
    return Outcome([], verdict)


# -- the claims ----------------------------------------------------------------------------


def _compared_claim(
    results: store.Store, claim: Claim, profile: str | None, reading: Reading
) -> Outcome:
    runs: dict[tuple[str, str], analysis.MethodRuns] = {}
    profiles: dict[str, str] = {}
    needed = {(c.env, m) for c in claim.comparisons for m in (c.a, c.b)}
    for fid in claim.figure.split("+"):
        fig = experiments.get_figure(fid)
        fr = analysis.load_figure_runs(results, fig, profile, reading=reading)
        fr.missing = [k for k in fr.missing if k in needed]  # only what the rule compares
        gone = _missing(fr, bool(runs) or any(k in needed for k in fr.runs), needed)
        if gone:
            return gone
        runs |= fr.runs
        compared = {c.env for c in claim.comparisons}
        profiles |= {e: p for e, p in fr.profiles.items() if e in compared}
    prof = analysis.profile_label(profiles) if profiles else "paper"
    lines: list[str] = []
    verdicts = []
    seeds: set[int] = set()
    counts: dict[str, int] = {}  # "env/method" -> its seeds, as judged
    for c in claim.comparisons:
        a, b = runs[(c.env, c.a)], runs[(c.env, c.b)]
        seeds |= {len(a.seeds), len(b.seeds)}
        counts |= {f"{c.env}/{c.a}": len(a.seeds), f"{c.env}/{c.b}": len(b.seeds)}
        j = judge_comparison(c, a, b)
        verdicts.append(j.verdict)
        lines.append(describe(j))
    lines += _staying(claim, runs)
    for env in dict.fromkeys(c.env for c in claim.comparisons):
        if registry.is_grid(env):
            spec = next(r.spec for (e, _), r in runs.items() if e == env)
            floor = oracle.oracle_for(spec)
            lines.append(
                f"- {env} oracle (the optimal policy under the same ε and cap): its expected "
                f"10-episode mean reaches 0 after {_fmt_first(floor.first_threshold_episode)}, "
                "where a method's expected curve can first; one run of it, its own mean "
                f"noisy, first does after {oracle.describe_passage(floor.first_passage)}"
            )
    if claim.convergence_levels is not None:
        env, methods = claim.convergence_levels
        levels = ", ".join(f"{m} {fmt(convergence_level(runs[(env, m)]))}" for m in methods)
        lines.append(f"- {env} convergence levels (the figure's dotted lines): {levels}")
    lines += arms.attribution_note(claim, results)
    judged = dict.fromkeys((c.env, m) for c in claim.comparisons for m in (c.a, c.b))
    lines.append(f"- made on: {analysis.devices_words([runs[k] for k in judged])}")
    verdict = caveated(Verdict(combine(verdicts)), seeds, profiles)
    infeasible = _infeasible(claim, reading)
    if infeasible:
        verdict = Verdict("infeasible", lean=verdict, infeasible=infeasible)
    envs = {c.env for c in claim.comparisons}
    context = f"profile {prof}, reading {reading.label_for_all(envs)}, {_seeds_per_run(counts)}"
    final = claim.final_seeds
    if final is not None and reading.name == readings.DEFAULT_READING:
        n = min(seeds)
        context += (
            f"; final: the {final} declared seeds"
            if n >= final
            else f"; provisional: {n} of the {final} seeds declared for its final verdict"
        )
    return Outcome(lines, verdict, context)


def _staying(claim: Claim, runs: Mapping[tuple[str, str], analysis.MethodRuns]) -> list[str]:
    """The secondary metric beside each time comparison (it judges nothing): from when
    the moving average stays at or above the threshold, per method, and how many seeds
    end above it. A first passage that falls back ("reached" at 42, ending at -507)
    shows here as a late or missing stay."""
    out = []
    for env in dict.fromkeys(c.env for c in claim.comparisons if c.metric == "time"):
        arms = dict.fromkeys(m for c in claim.comparisons if c.env == env for m in (c.a, c.b))
        cells = []
        for arm in arms:
            r = runs[(env, arm)]
            stay = per_seed_stay(r)
            t = stats.time_to_threshold(stay)
            ended = int(np.isfinite(stay).sum())
            median = "never" if math.isinf(t.median) else f"{t.median:,.0f}"
            cells.append(f"{arm} median {median} ({ended} of {len(stay)} seeds end above)")
        unit = "episode" if registry.is_grid(env) else "env step"
        out.append(
            f"- {env}, secondary (judges no claim): the {unit} from which the moving average "
            f"stays at or above the threshold to the end: {'; '.join(cells)}"
        )
    return out


def _seeds_per_run(counts: dict[str, int]) -> str:
    """How many seeds the judged arms have: "5 seeds per run", or where they differ
    (every banked seed is judged) "5 seeds per run, 7 for maze8/one-step"."""
    low = min(counts.values())
    more = " and ".join(f"{n} for {k}" for k, n in counts.items() if n != low)
    return f"{n_seeds(low)} per run" + (f", {more}" if more else "")


def _activation_claim(
    results: store.Store, claim: Claim, profile: str | None, reading: Reading
) -> Outcome:
    from practicecli.thesis import similarity

    lines: list[str] = []
    verdicts: list[tuple[str, str]] = []  # (environment, category), one per figure judged
    used: list[analysis.MethodRuns] = []
    seeds: set[int] = set()
    profiles: dict[str, str] = {}
    for fid in claim.figure.split("+"):
        fig = experiments.get_figure(fid)
        fr = analysis.load_figure_runs(results, fig, profile, reading=reading)
        panel = fig.panels[0]
        one = fr.runs.get((panel.env, "one-step"))
        if one is None:
            lines.append(f"- {fid}: runs missing ({panel.env}/one-step)")
            continue
        profiles[panel.env] = fr.profile_of(panel.env)
        pooled = similarity.pool(one, fr.runs.get((panel.env, "base")))
        verdict, lo, hi = claim7_verdict(pooled.shares)
        seeds.add(len(one.seeds))
        corr = pooled.correlations
        ref = pooled.reference_share()
        ref_words = (
            f"{ref:.0%} of base DQN's filters >= {similarity.SAME_CORR} between initialisation "
            "and after RL training"
            if pooled.reference
            else f"no base reference ({pooled.reference_missing})"
        )
        first = pooled.seeds[0]
        lines.append(
            f"- {panel.env} ({fid}), {n_seeds(len(one.seeds), 'one-step ')} pooled: share of live "
            f"conv-3 filters with correlation >= {similarity.SAME_CORR}: mean "
            f"{np.nanmean(pooled.shares):.0%} [95% CI {lo:.0%}, {hi:.0%}]; correlation "
            f"median {np.median(corr):.2f} over {len(corr)} (seed, filter) pairs; "
            f"{pooled.dead} filters dead in both networks, excluded, {pooled.dead_one} dead in "
            f"one only, scored 0; reference: {ref_words}; linear CKA (seed {first.seed}): "
            + ", ".join(
                f"{k} {v:.3f} (untrained {first.cka_untrained[k]:.3f})"
                for k, v in first.cka.items()
            )
            + pooled.dead_words()
        )
        verdicts.append((panel.env, verdict))
        used += [r for r in (one, fr.runs.get((panel.env, "base"))) if r is not None]
    if used:
        lines.append(f"- made on: {analysis.devices_words(used)}")
    if not verdicts:
        return Outcome(lines, Verdict("inconclusive"), "no runs for either figure")
    prof = analysis.profile_label(profiles)
    return Outcome(
        lines,
        claim7_combined(verdicts, seeds, profiles),
        f"profile {prof}, reading {reading.label_for_all(profiles)}",
    )


def assess(
    results: store.Store, profile: str | None = None, reading: Reading | None = None
) -> list[ClaimResult]:
    """Every claim judged on the runs of ``reading`` (the default reading if None)."""
    r = readings.get(reading)
    any_runs = results.runs.is_dir() and bool(results.manifests())
    if not any_runs:
        raise PracticeError(
            f"no runs in {results.root}; make them with `practice run fig5.5 fig5.10 --seeds 5 "
            f"--profile quick`"
        )
    out = []
    for claim in CLAIMS:
        if claim.comparisons:
            metrics = dict.fromkeys(c.metric for c in claim.comparisons)
            words = "; ".join(METRIC_WORDS[m] for m in metrics) + "."
            rule = "; ".join(c.rule() for c in claim.comparisons) + "."
        else:
            words, rule = "", f"{CLAIM7_RULE}."
        handler = {"comparisons": _compared_claim, "activations": _activation_claim}[
            claim.judged_by
        ]
        try:
            outcome = handler(results, claim, profile, r)
        except PracticeError as exc:
            outcome = Outcome([], Verdict("inconclusive", caveats=(str(exc),)))
        out.append(ClaimResult(claim, words, rule, outcome))
    return out


def readings_with_runs(results: store.Store) -> list[Reading]:
    """The named readings that label some run in the store, the default first."""
    labels = {m.reading for m in results.manifests()}
    names = [
        readings.DEFAULT_READING,
        *(n for n in readings.READINGS if n != readings.DEFAULT_READING),
    ]
    return [readings.get(n) for n in names if n in labels]


def _cell(cr: ClaimResult) -> str:
    """A claim's cell in the table by reading: its category; "runs missing" where some
    of its rule's runs are there and not all; "-" where none is."""
    if cr.verdict.runs_missing:
        return "runs missing" if cr.verdict.runs_found else "-"
    return "-" if cr.outcome.context == "no runs for either figure" else cr.category


BY_READING_WORDS = (
    "Each claim judged on the runs of each reading that has some, apart (`-`: no runs of "
    "that reading for the claim; runs missing: some of its rule's runs, not all). The "
    "named readings change only the maze's settings, so an Atari claim is judged on the "
    "same runs in every column."
)


def verdicts_by_reading(
    results: store.Store, profile: str | None, headline: Sequence[ClaimResult], reading: Reading
) -> tuple[list[str], list[list[str]]]:
    """(headers, rows): one row per claim, one column per reading with runs in the store
    (the headline's reading first); a cell is the claim's category there, '-' where that
    reading has no runs for the claim. Readings are judged apart, never together."""
    others = [r for r in readings_with_runs(results) if r.name != reading.name]
    judged = {reading.name: list(headline)}
    for r in others:
        judged[r.name] = assess(results, profile, r)
    names = [reading.name, *(r.name for r in others)]
    headers = ["claim", *(f"`{n}`" + (" (headline)" if n == reading.name else "") for n in names)]
    rows = []
    for i, cr in enumerate(headline):
        cells = []
        for n in names:
            c = judged[n][i]
            cells.append(_cell(c))
        rows.append([f"{cr.claim.number} ({cr.claim.figure.replace('+', ', ')})", *cells])
    return headers, rows


def intro(reading: Reading) -> list[str]:
    return [
        "Each claim in the thesis's words, its rule (declared before the runs), our numbers "
        "with 95% bootstrap intervals over seeds, and a verdict.",
        f"Reading of the open maze settings: `{reading.name}` ({reading.describe_overrides()}; "
        "`practice readings`). Runs of other readings are not used.",
    ]


def to_markdown(
    claims: Sequence[ClaimResult],
    reading: Reading,
    by_reading: tuple[list[str], list[list[str]]] | None = None,
) -> str:
    out = ["# Does the thesis hold up?", ""]
    for paragraph in intro(reading):
        out += [paragraph, ""]
    if by_reading is not None and len(by_reading[0]) > 2:
        out += [
            "## Every verdict under every reading",
            "",
            BY_READING_WORDS + " The sections below are the headline's.",
            "",
            markdown.table(*by_reading).rstrip("\n"),
            "",
        ]
    for cr in claims:
        claim = cr.claim
        out += [f"## Claim {claim.number} ({claim.figure})", "", f"> {claim.words}", ""]
        if cr.metrics:
            out += [f"Metrics: {cr.metrics}", ""]
        out += [f"Rule: {cr.rule}", ""]
        out += cr.outcome.lines()
        out.append("")
    return "\n".join(out)


def build_report(
    results: store.Store, profile: str | None = None, reading: Reading | None = None
) -> str:
    r = readings.get(reading)
    claims = assess(results, profile, r)
    text = to_markdown(claims, r, verdicts_by_reading(results, profile, claims, r))
    # to_markdown ends on its last line's newline: one more leaves a blank line before a heading
    sections = [*arms.attribution_lines(results), *atari100k.question_lines(results)]
    return text + "\n" + "\n".join(sections)
