"""The documentation: the MkDocs site builds strictly, the README stays a user's guide of a few screens, and the
product's prose (the README, the site's pages, every command's --help) carries no history: no dates, commit hashes
or issue numbers. Those belong to CHANGELOG.md and benchmarks/results/*.json."""

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_LIMIT = 15 * 1024  # bytes

ISSUE = re.compile(r"\bissues?\s*#?\s*\d", re.I)
ISO_DATE = re.compile(r"20\d\d-\d\d-\d\d")
HEXISH = re.compile(r"\b[0-9a-f]{7,12}\b")  # a commit hash has both a digit and a letter (see _history)


def _hook():
    """docs/hooks/handeye_docs.py, the build hook that generates the command-line reference and the benchmarks' table."""
    spec = importlib.util.spec_from_file_location("handeye_docs_hook", ROOT / "docs" / "hooks" / "handeye_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _history(text: str) -> list[str]:
    """The dates, commit hashes and issue numbers in a text."""
    found = [m.group(0) for m in ISSUE.finditer(text)] + [m.group(0) for m in ISO_DATE.finditer(text)]
    found += [t for t in HEXISH.findall(text) if re.search(r"\d", t) and re.search(r"[a-f]", t)]
    return found


def _prose_files() -> list[Path]:
    """README.md and every Markdown page of the documentation (CHANGELOG.md lives at the root and is history)."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def test_the_site_builds_strictly(tmp_path):
    """`mkdocs build --strict`: a warning (a broken link or anchor, a page missing from the nav, a nav entry without
    its page) fails the build, and the build must print none."""
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
    output = done.stdout + done.stderr
    assert done.returncode == 0, output
    assert not re.search(r"^(WARNING|ERROR)\b", output, re.M), output
    for page in ("index", "cli", "performance", "results", "semantics", "geometry"):
        assert (tmp_path / "site" / ("index.html" if page == "index" else f"{page}/index.html")).is_file(), page
    cli = (tmp_path / "site" / "cli" / "index.html").read_text(encoding="utf-8")
    assert "handeye evolve" in cli and "--population" in cli, "the command-line reference was not generated"
    assert "<!-- generated:" not in (tmp_path / "site" / "performance" / "index.html").read_text(encoding="utf-8")


def test_every_page_is_in_the_nav_and_every_nav_entry_has_its_page():
    """The nav lists each page of docs/ once (the build also warns of a page left out: `validation.omitted_files`)."""
    import yaml

    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))

    def pages(entries):
        for entry in entries:
            value = next(iter(entry.values())) if isinstance(entry, dict) else entry
            yield from (pages(value) if isinstance(value, list) else [value])

    listed = list(pages(config["nav"]))
    docs = ROOT / config.get("docs_dir", "docs")
    on_disk = sorted(str(p.relative_to(docs)) for p in docs.rglob("*.md") if "hooks" not in p.parts)
    assert sorted(listed) == on_disk
    assert len(listed) == len(set(listed))


def test_the_readme_is_at_most_15_kb():
    size = len((ROOT / "README.md").read_bytes())
    assert size <= README_LIMIT, f"README.md is {size:,} bytes; at most {README_LIMIT:,}: move detail to docs/"


@pytest.mark.parametrize("path", _prose_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_the_prose_carries_no_history(path):
    """No issue numbers, ISO dates or commit hashes in the README and the documentation, their generated blocks
    (printed from the snapshot) included."""
    text = path.read_text(encoding="utf-8")
    assert not _history(text), f"{path.relative_to(ROOT)}: {_history(text)}: history goes to CHANGELOG.md or benchmarks/results/"


def test_the_generated_pages_carry_no_history():
    """What the build hook writes into the site: every command's --help (the whole command tree of
    `typer.main.get_command(handeye.cli.app)`) and the benchmarks' latest figures."""
    hook = _hook()
    helps = hook.command_helps()
    assert len(helps) > 10 and all(text.strip() for _, text in helps)
    assert {"handeye", "handeye evolve", "handeye rig check", "handeye scene render"} <= {path for path, _ in helps}
    for path, text in helps:
        assert not _history(text), f"`{path} --help`: {_history(text)}"
    table = hook.benchmarks_table()
    assert table.count("\n") >= 10 and not _history(table), _history(table)


def test_the_history_patterns_catch_what_they_should_and_nothing_else():
    assert _history("as issue 3 asked") and _history("Issues #12 and 13") and _history("Issue 7's target")
    assert _history("on 2026-12-17") and _history("at 7abb914 against 3e3836c") and _history("commit cf36b06.")
    assert not _history("the first rule, 1,000 runs, 0.315, 2,735 of 3,640 programs, 12 mm, v0.1, deadbeef, 1234567")
    assert not _history("a digest a151a266823863ee (16 digits), e7, ff, 1e-6 mm")
