"""MkDocs hook: the pages that are generated when the site is built, so that they cannot drift.

- ``cli.md``: every command's ``--help``, rendered from the command line itself
  (``typer.main.get_command(handeye.cli.app)``, walked recursively).
- ``performance.md``: the latest figure of each benchmark, read from ``benchmarks/results/*.json``.

Each page holds a placeholder comment that the hook replaces (``<!-- generated:cli-reference -->`` and
``<!-- generated:benchmarks -->``). tests/test_docs.py imports this file to check the same texts.
"""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results"
CLI_PLACEHOLDER = "<!-- generated:cli-reference -->"
BENCHMARKS_PLACEHOLDER = "<!-- generated:benchmarks -->"
WIDTH = 88  # the help texts are wrapped at a fixed width, whatever the terminal that builds the site


def command_helps() -> list[tuple[str, str]]:
    """(command path, ``--help`` text) of every command and group, depth first in the order ``--help`` lists them."""
    import typer
    import typer.main

    from handeye.cli import app

    def walk(command, ctx):
        yield ctx.command_path, command.get_help(ctx)
        if hasattr(command, "list_commands"):
            for name in command.list_commands(ctx):
                sub = command.get_command(ctx, name)
                if sub is not None and not getattr(sub, "hidden", False):
                    yield from walk(sub, typer.Context(sub, info_name=name, parent=ctx))

    root = typer.main.get_command(app)
    return list(walk(root, typer.Context(root, info_name="handeye", terminal_width=WIDTH, max_content_width=WIDTH)))


def cli_reference() -> str:
    """The command-line reference: one section per command, its help text as ``--help`` prints it."""
    out = []
    for path, text in command_helps():
        level = "##" if path.count(" ") <= 1 else "###"
        out.append(f"{level} `{path}`\n\n```text\n{text.rstrip()}\n```\n")
    return "\n".join(out)


def benchmark_results() -> list[dict]:
    """Every benchmark result file, in the order of their "order" keys."""
    files = [json.loads(p.read_text(encoding="utf-8")) for p in sorted(RESULTS.glob("*.json"))]
    return sorted(files, key=lambda b: b.get("order", len(files) + 1))


def _cell(text) -> str:
    return "-" if text in (None, "") else str(text).replace("|", "\\|").replace("\n", " ")


def benchmarks_table() -> str:
    """The latest measurement of each benchmark (the last one of its file that is not marked ``"kept": false``, an idea
    tried and undone): what, figure, target and whether it was met, the figure the speed work started from, the command."""
    rows = ["| what | latest figure | target | met | started at | command |", "| --- | --- | --- | --- | --- | --- |"]
    for bench in benchmark_results():
        timings = [m for m in bench.get("measurements", []) if m.get("kept") is not False]  # not the tried-and-undone
        if not timings:
            continue
        latest, target, start = timings[-1], bench.get("target") or {}, bench.get("starting_figure") or {}
        rows.append(f"| {_cell(bench['what'])} | {_cell(latest['summary'])} | {_cell(target.get('text'))} | "
                    f"{_cell(latest.get('verdict'))} | {_cell(start.get('text'))} | `{_cell(bench['command'])}` |")
    return "\n".join(rows)


def on_page_markdown(markdown: str, page, config, files) -> str:  # noqa: ARG001 (MkDocs' hook signature)
    if CLI_PLACEHOLDER in markdown:
        markdown = markdown.replace(CLI_PLACEHOLDER, cli_reference())
    if BENCHMARKS_PLACEHOLDER in markdown:
        markdown = markdown.replace(BENCHMARKS_PLACEHOLDER, benchmarks_table())
    return markdown
