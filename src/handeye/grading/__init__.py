"""Grading: Koza's statistics and the intervals every verdict is decided on, the verdicts themselves, and
the grading of vision and the table against the lab's ground truth."""
