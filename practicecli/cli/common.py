"""What every `practice` command shares: the Typer app, the consoles, the option types,
the input checks, and the one place (``handle``) where a PracticeError becomes one line on
stderr and its exit code (2 usage, 1 runtime)."""

from __future__ import annotations

import contextlib
import functools
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from practicecli.errors import Interrupted, PracticeError, UsageError, disk_error, positive_int
from practicecli.results import store
from practicecli.run import progress
from practicecli.specs import readings
from practicecli.specs.config import (
    COMPILE_MODES,
    PRECISIONS,
    PROFILES,
)

QUICKSTART = """\b
First steps (docs/quickstart.md):
  practice list --profile quick                  what there is, and its cost here
  practice run fig5.5 --seeds 5 --profile quick  the main job (runs go to results/)
  practice plot fig5.5                           its figure, into figures/
  practice compare base one-step                 the methods side by side
  practice report --results-dir evidence/paper   the verdicts, from the banked runs
"""

app = typer.Typer(
    name="practice",
    help="Reproduce the figures and claims of the 'Practice' DQN thesis (Kancharla, 2019).",
    epilog=QUICKSTART,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # docstrings reflow: a single line break is a space
)


class _Console(Console):
    def on_broken_pipe(self) -> None:
        """`practice show fig5.5 | head`: the reader closed the pipe, having what it
        wanted; not a run-time failure (rich's default exits 1)."""
        import os

        self.quiet = True
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        raise SystemExit(0)


# Nothing the CLI prints is console markup. Off a terminal (a pipe, a file) tables print at
# their natural width instead of being squeezed into rich's default 80 columns.
OFF_TERMINAL_WIDTH = 10_000
out = _Console(markup=False, width=None if sys.stdout.isatty() else OFF_TERMINAL_WIDTH)


class PlainTable(Table):
    """A rich table whose headers and cells are plain text, never console markup: a cell
    such as "not reached [not reached, not reached]" or a header "E[return]" would
    otherwise lose its brackets to rich's style-tag parser."""

    def add_column(self, header: Any = "", *args: Any, **kwargs: Any) -> None:
        super().add_column(Text(header) if isinstance(header, str) else header, *args, **kwargs)

    def add_row(self, *cells: Any, **kwargs: Any) -> None:
        super().add_row(*(Text(c) if isinstance(c, str) else c for c in cells), **kwargs)


err = Console(stderr=True, markup=False)


PROFILE_HELP = (
    "Use runs of this profile (default: per environment, the most complete, paper first)."
)


def _version(value: bool) -> None:
    if value:
        import torch

        from practicecli import __version__
        from practicecli.results import provenance

        cuda = torch.version.cuda or "none"
        gpu = "available" if torch.cuda.is_available() else "not available"
        commit = provenance.git_commit() or "not a git checkout"
        out.print(
            f"practicecli {__version__} (commit {commit}); torch {torch.__version__}, "
            f"CUDA {cuda} ({gpu}); Python {sys.version.split()[0]}",
            markup=False,
            highlight=False,
        )
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Reproduce the figures and claims of the 'Practice' DQN thesis (Kancharla, 2019)."""


def _plain_metavar(self: Any, ctx: Any) -> str | None:
    """Help screens: no type after a flag, and TEXT / N / PATH placeholders instead of
    Python's type names (`<bool>`, `<list[str]>`) that Typer >= 0.26 prints."""
    if getattr(self, "metavar", None) is not None:
        return str(self.metavar)
    if getattr(self, "is_flag", False):
        return None
    shown = str(self.display_type(ctx)).strip("<>")
    many = shown.startswith("list[") or getattr(self, "nargs", 1) != 1
    shown = shown.removeprefix("list[").removesuffix("]")
    word = {"int": "N", "float": "X", "path": "PATH", "bool": "", "str": "TEXT"}.get(shown, "TEXT")
    return f"{word}..." if many else word


try:  # a cosmetic hook into Typer's help rendering; without it help still works
    from typer.core import TyperArgument, TyperOption

    TyperOption.display_type_rich = _plain_metavar  # type: ignore[method-assign]
    TyperArgument.display_type_rich = _plain_metavar  # type: ignore[method-assign]
except (ImportError, AttributeError):  # pragma: no cover
    pass


F = TypeVar("F", bound=Callable[..., Any])


def handle(func: F) -> F:
    """Turn a PracticeError into one line on stderr and its exit code."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except BrokenPipeError:  # `practice show fig5.5 | head`: the reader is done
            raise
        except PracticeError as exc:
            prefix = "" if isinstance(exc, Interrupted) else "error: "
            err.print(f"{prefix}{exc}", markup=False, highlight=False, soft_wrap=True)
            raise typer.Exit(exc.exit_code) from None
        except OSError as exc:  # a write outside any run (figures, tables, the store)
            err.print(f"error: {disk_error(exc, Path('.'))}", markup=False, soft_wrap=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            err.print("interrupted; rerun the same command to continue", markup=False)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


ResultsDir = Annotated[Path, typer.Option("--results-dir", help="Results store.")]


Profile = Annotated[str, typer.Option("--profile", help=f"One of {', '.join(PROFILES)}.")]


DeviceOpt = Annotated[str, typer.Option("--device", help="auto, cpu or cuda.")]


PrecisionOpt = Annotated[str, typer.Option("--precision", help="fp32 or bf16.")]


CompileOpt = Annotated[
    str,
    typer.Option(
        "--compile", help="torch.compile the DQN update: auto (runs of 100,000+ RL steps), on, off."
    ),
]


ReadingOpt = Annotated[
    str | None,
    typer.Option(
        "--reading",
        help="How the thesis's open settings are read: a name from `practice readings` "
        "or a .toml file (default: the project's default reading).",
    ),
]


SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override a spec field, KEY=VALUE (repeatable); see `show`."),
]


TABLE_FORMATS = ("table", "markdown", "json")


FormatOpt = Annotated[
    str,
    typer.Option(
        "--format",
        help="table (rich; at its natural width off a terminal), markdown or json.",
    ),
]


def check_format(fmt: str, valid: tuple[str, ...] = TABLE_FORMATS) -> str:
    if fmt not in valid:
        raise UsageError(f"--format {fmt}: unknown (valid: {', '.join(valid)})")
    return fmt


def emit_table(
    title: str,
    headers: list[str],
    body: Sequence[Sequence[str]],
    fmt: str,
    records: list[dict[str, Any]] | None = None,
    **column: Any,
) -> None:
    """One table in the chosen --format: a rich table, a markdown table under its title in
    bold, or JSON (``records`` where given: the raw values, not the cells' words)."""
    import json

    if fmt == "json":
        rows = records
        if rows is None:
            rows = [dict(zip(headers, r, strict=True)) for r in body]
        sys.stdout.write(json.dumps(rows) + "\n")
    elif fmt == "markdown":
        from practicecli.results import markdown

        sys.stdout.write(f"**{title}**\n\n" + markdown.table(headers, body))
    else:
        table = PlainTable(title=title)
        for h in headers:
            table.add_column(h, **column)
        for row in body:
            table.add_row(*row)
        out.print(table)


def check_profile(profile: str) -> str:
    if profile not in PROFILES:
        raise UsageError(f"--profile {profile}: unknown profile (valid: {', '.join(PROFILES)})")
    return profile


SEEDS_VALID = "a positive whole number N (seeds 0..N-1), a range A-B (A..B) or a list A,B,C"


def parse_seeds(text: str) -> list[int]:
    """``--seeds``: "5" is seeds 0-4; "5-9" is 5..9; "4,3" is 4 then 3 (in that order, so a
    second machine can take a figure's seeds from the top while a first goes up)."""
    import re

    if re.fullmatch(r"\d+", text):
        return list(range(positive_int("--seeds", text, SEEDS_VALID)))
    span = re.fullmatch(r"(\d+)-(\d+)", text)
    if span and int(span[1]) <= int(span[2]):
        return list(range(int(span[1]), int(span[2]) + 1))
    if re.fullmatch(r"\d+(,\d+)+", text):
        seeds = [int(x) for x in text.split(",")]
        if len(set(seeds)) == len(seeds):
            return seeds
    raise UsageError(f"--seeds {text}: must be {SEEDS_VALID}, each seed once")


def fmt_duration(seconds: float | None) -> str:
    return progress.fmt_duration(seconds)


def reading_of(name: str | None) -> readings.Reading:
    return readings.get(name)


def existing_store(path: Path, flag: str) -> store.Store:
    if not (path / "runs").is_dir():
        raise UsageError(f"{flag} {path}: not a results store (no runs/ directory)")
    return store.Store(path)


EVIDENCE_DIR = Path("evidence")  # where a clone of the repository keeps its banked runs


def is_empty_store(root: Path) -> bool:
    runs = root / "runs"
    return not runs.is_dir() or not any(runs.iterdir())


def evidence_hint(
    root: Path, envs: list[str] | None = None, methods: list[str] | None = None
) -> str:
    """Where ``root`` holds no runs and a clone's banked evidence (./evidence/*) has
    finished runs of these environments (and methods): "results holds no runs; the
    banked evidence does: add --results-dir evidence/paper (maze8, maze16); ". Empty
    otherwise (the store has runs, or nothing banked matches)."""
    if not is_empty_store(root) or not EVIDENCE_DIR.is_dir():
        return ""
    hits = []
    for study in sorted(p for p in EVIDENCE_DIR.iterdir() if (p / "runs").is_dir()):
        try:
            held = [
                m for m in store.Store(study).manifests()
                if m.is_done and (envs is None or m.env in envs)
                and (methods is None or m.method in methods)
            ]  # fmt: skip
        except PracticeError:  # a banked store this version cannot read: no hint from it
            continue
        if held:
            what = ", ".join(dict.fromkeys(f"{m.env} at {m.profile}" for m in held))
            hits.append(f"--results-dir {study} ({what})")
    if not hits:
        return ""
    return f"{root} holds no runs, but the banked evidence does: add {' or '.join(hits)}; "


def check_output_file(path: Path, flag: str) -> None:
    """A file option (``--output``, ``--html``) must name a file, checked before any work."""
    if path.is_dir():
        raise UsageError(f"{flag} {path}: is a directory; give a file name")
    parent = next((p for p in path.parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise UsageError(f"{flag} {path}: cannot be created ({parent} is a file)")


def check_env(env: str) -> None:
    from practicecli.specs.config import ENVS

    if env not in ENVS:
        raise UsageError(f"--env {env}: unknown environment (valid: {', '.join(ENVS)})")


def check_counts(*options: tuple[str, int]) -> None:
    for name, value in options:
        if value < 1:
            raise UsageError(f"{name} {value}: must be >= 1")


def check_precision(precision: str) -> None:
    if precision not in PRECISIONS:
        raise UsageError(f"--precision {precision}: unknown (valid: {', '.join(PRECISIONS)})")


def check_compile(mode: str) -> None:
    if mode not in COMPILE_MODES:
        raise UsageError(f"--compile {mode}: unknown (valid: {', '.join(COMPILE_MODES)})")


try:  # Typer >= 0.26 vendors click; older versions depend on it.
    from typer._click.exceptions import UsageError as ClickUsageError
except ImportError:  # pragma: no cover
    from click.exceptions import UsageError as ClickUsageError  # type: ignore[no-redef,assignment]


def main() -> None:
    """Console entry point: Typer's own usage errors also become one line, exit 2."""
    try:
        rc = app(standalone_mode=False, prog_name="practice")
    except ClickUsageError as exc:
        message = exc.format_message()
        if type(exc).__name__ == "NoArgsIsHelpError":  # `practice` alone: show the help
            out.print(message or (exc.ctx.get_help() if exc.ctx else ""), markup=False)
            sys.exit(0)
        hint = f" (see `{exc.ctx.command_path} --help`)" if exc.ctx else ""
        err.print(f"error: {message}{hint}", markup=False, soft_wrap=True)
        sys.exit(2)
    except BrokenPipeError:  # `practice show fig5.5 | head`: the reader has what it wanted
        import os

        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(0)
    except typer.Abort:
        err.print("interrupted; rerun the same command to continue", markup=False)
        sys.exit(130)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    sys.exit(rc if isinstance(rc, int) else 0)
