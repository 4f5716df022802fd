"""Shared fixtures: every test gets its own table cache."""

import pytest


@pytest.fixture(autouse=True)
def _private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("HANDEYE_CACHE", str(tmp_path_factory.mktemp("cache")))


@pytest.fixture
def no_table(monkeypatch):
    """Fail the test if a command gets as far as the look-up table (building one takes a minute). The modules that
    bind ``table_for`` by name are imported first and patched too, so that none keeps the refusal after the test."""
    import handeye.study.reproduce  # noqa: F401  (binds table_for at import)
    import handeye.study.worlds  # noqa: F401

    def refuse(*args, **kwargs):
        raise AssertionError("the command reached the look-up table")

    for module in ("handeye.study.rig", "handeye.study.worlds", "handeye.study.reproduce"):
        monkeypatch.setattr(f"{module}.table_for", refuse)
