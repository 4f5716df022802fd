"""``python -m handeye.cli``."""

from handeye.cli import main

main()
