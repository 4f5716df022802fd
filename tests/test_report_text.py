"""The report a user reads names every target by what it is: no issue numbers, commits or dates in its text,
even when drawn from a results file of release 0.1.0 (the committed snapshot)."""

import html
import json
import re
from pathlib import Path

from handeye.grading.verdicts import PROBLEM3_CLAIM, ROBUST_CLAIM, named
from handeye.presentation.report import write_report

SNAPSHOT = Path(__file__).resolve().parents[1] / "docs" / "results" / "reproduce.json"
HISTORY = re.compile(r"\bissues? #?\d+|\b(?=[0-9a-f]{7,12}\b)(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,12}\b|\b20\d\d-\d\d-\d\d\b", re.I)


def test_the_report_of_the_snapshot_names_no_issue_commit_or_date(tmp_path):
    page = write_report(tmp_path, json.loads(SNAPSHOT.read_text()), {}, None).read_text()
    text = html.unescape(re.sub(r"<[^>]+>|data:[^\"']+", " ", page))  # the words, not the markup or embedded images
    assert not HISTORY.findall(text), HISTORY.findall(text)[:5]
    assert ROBUST_CLAIM in text and PROBLEM3_CLAIM in text


def test_named_renames_the_robust_claims_by_what_they_say_and_nothing_else():
    assert named("Issue 7's target: robust programs succeed in at least 95% of robot trials from perturbed starts (problem1). Ours: 1") == \
        f"{ROBUST_CLAIM}: robust programs succeed in at least 95% of robot trials from perturbed starts (problem1). Ours: 1"
    assert named("Issue 13's goal: at least 5 robust programs, succeeding in at least 90% of robot trials (problem3).") == \
        f"{PROBLEM3_CLAIM}: at least 5 robust programs, succeeding in at least 90% of robot trials (problem3)."
    for text in ("The paper's ordering E(P2) < E(P1) < E(P3): holds", f"{ROBUST_CLAIM}: robust programs succeed in at least 95% of robot trials (p)"):
        assert named(text) == text
    assert not HISTORY.search(named("Issue 7's target: robust programs succeed in at least 95% of robot trials"))
    assert HISTORY.search("see issue 7") and HISTORY.search("at e9ae654") and HISTORY.search("on 2026-12-22") and not HISTORY.search("1,000 runs")
