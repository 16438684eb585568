"""A figure's files and where they came from: the look it was drawn with (``Look``), its
origin (store, profile, reading, commit, seeds, aggregate) in the PNG's and PDF's
metadata and a sidecar ``NAME.md`` (``Origin``, ``save``), and the refusal to replace a
figure drawn from another store or profile (``check_replace``)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.figure import Figure as MplFigure

from practicecli.envs import registry
from practicecli.errors import UsageError
from practicecli.results import files, markdown, store
from practicecli.specs.config import RunSpec
from practicecli.specs.readings import Reading


@dataclass
class Drawn:
    figure: str
    files: list[Path]
    profile: str | None
    seeds: dict[str, int]  # "env/method" -> seeds used


@dataclass(frozen=True)
class Look:
    """How `practice plot` draws (``--estimator``, ``--seed-lines``, ``--replace``). The
    default is the thesis's look: the mean over seeds with its 95% band."""

    estimator: str = "mean"  # stats.ESTIMATORS
    seed_lines: bool = False  # a faint line per seed under the aggregate
    replace: bool = False  # replace a file drawn from another store or profile

    def suffix(self) -> str:
        """What a file name says of a look other than the default: fig5.5-median-seeds."""
        return ("" if self.estimator == "mean" else f"-{self.estimator}") + (
            "-seeds" if self.seed_lines else ""
        )

    def words(self) -> str:
        agg = {"mean": "mean", "median": "median", "iqm": "interquartile mean"}[self.estimator]
        seeds = "; a faint line per seed" if self.seed_lines else ""
        return f"{agg} over seeds with its 95% bootstrap band{seeds}"


@dataclass(frozen=True)
class Origin:
    """Where a drawn file came from: written into its PNG/PDF metadata and into the
    sidecar ``<name>.md`` beside it, and read back (as text, from the sidecar) so that a
    draw from another store or profile never silently replaces it."""

    store: str | None  # the results store as given (None: the figure reads no runs)
    profile: str | None
    reading: str
    commit: str
    look: str = ""
    seeds: str = ""

    def rows(self) -> list[tuple[str, str]]:
        rows = [("store", self.store or "-"), ("profile", self.profile or "-"),
                ("reading", self.reading), ("commit", self.commit)]  # fmt: skip
        rows += [(k, v) for k, v in (("seeds", self.seeds), ("aggregate", self.look)) if v]
        return rows

    def words(self) -> str:
        return "; ".join(f"{k} {v}" for k, v in self.rows())

    def section(self) -> str:
        return "## Drawn from\n\n" + markdown.table(["", "value"], self.rows())


def origin_of(
    results: store.Store | None,
    profile: str | None,
    reading: Reading | str | None,
    look: Look | None = None,
    seeds: dict[str, int] | None = None,
    envs: Sequence[str] = (),
) -> Origin:
    """Where a figure was drawn from. ``envs``: the figure's environments; where the
    reading changes none of them (the named readings change the maze only) the runs are
    labelled ``literal``, as their manifests are, not with the reading asked for."""
    from practicecli import __version__
    from practicecli.results import provenance
    from practicecli.specs import readings

    commit = provenance.git_commit()
    r = readings.get(reading)
    return Origin(
        store=None if results is None else str(results.root),
        profile=profile,
        reading=r.label_for_all(envs),
        commit=commit[:12] if commit else f"practicecli {__version__} (not a git checkout)",
        look=look.words() if look is not None else "",
        seeds=", ".join(f"{k} {n}" for k, n in (seeds or {}).items()),
    )


def drawn_from(md_path: Path) -> dict[str, str]:
    """The "Drawn from" rows of an existing sidecar, read as text ({} if none)."""
    if not md_path.is_file():
        return {}
    text = md_path.read_text(errors="replace")
    if "## Drawn from" not in text:
        return {}
    rows = {}
    for line in text.split("## Drawn from", 1)[1].splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 2 and cells[0] not in ("", "---"):
            rows[cells[0]] = cells[1]
    return rows


def check_replace(figures_dir: Path, name: str, origin: Origin, look: Look | None) -> None:
    """Refuse (a usage error, nothing written) to draw over a file whose sidecar says it
    came from another store or profile, unless ``--replace``."""
    if (look is not None and look.replace) or origin.store is None:
        return
    old = drawn_from(figures_dir / f"{name}.md")
    if not old or old.get("store") in (None, "-"):
        return  # drawn by an older version, or by no store: nothing to compare
    mine = dict(origin.rows())
    if old.get("store") == mine["store"] and old.get("profile") == mine["profile"]:
        return
    raise UsageError(
        f"{figures_dir / name}.png: drawn from {old.get('store')} (profile "
        f"{old.get('profile')}); this one is from {mine['store']} (profile {mine['profile']}): "
        "pass --replace to replace it, or choose another --figures-dir"
    )


def save(
    fig: MplFigure,
    figures_dir: Path,
    name: str,
    origin: Origin,
    look: Look | None = None,
    md: list[str] | None = None,
    exts: tuple[str, ...] = ("png", "pdf"),
) -> list[Path]:
    """Write the figure (PNG and PDF, origin in their metadata) and its sidecar
    ``<name>.md`` (``md``, else the title, then the "Drawn from" section)."""
    check_replace(figures_dir, name, origin, look)
    sup = getattr(fig, "_suptitle", None)  # the figure's title, where it has one
    title = sup.get_text() if sup is not None else name
    out = []
    for ext in exts:
        buf = io.BytesIO()
        # no creation date: the same runs redraw byte-identical files
        meta = (
            {"CreationDate": None, "Title": title, "Subject": origin.words()}
            if ext == "pdf"
            else {"Title": title, "Description": origin.words(), "Source": origin.commit}
        )
        fig.savefig(buf, format=ext, dpi=150 if ext == "png" else None, bbox_inches="tight",
                    metadata=meta)  # fmt: skip
        path = figures_dir / f"{name}.{ext}"
        files.write_bytes(path, buf.getvalue())
        out.append(path)
    plt.close(fig)
    body = md if md is not None else [f"# {name}: {title}"]
    md_path = figures_dir / f"{name}.md"
    files.write_text(md_path, "\n".join(body).rstrip() + "\n\n" + origin.section())
    return [*out, md_path]


def setting_words(spec: RunSpec) -> str:
    """What a panel's title says beside its profile: the reading on the maze (the only
    settings readings change), the RL budget in agent steps on Atari ("100k agent steps")."""
    if registry.is_grid(spec.env.id):
        return f"reading {spec.reading}"
    steps = spec.schedule.rl_budget
    if steps >= 1_000_000:
        return f"{steps / 1e6:g}M agent steps"
    return f"{steps / 1e3:g}k agent steps" if steps >= 1000 else f"{steps} agent steps"
