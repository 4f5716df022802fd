"""Scene.to_toml and parse_scene are inverses."""

from __future__ import annotations

from dataclasses import fields, replace

import pytest
from hypothesis import given
from hypothesis import strategies as st

from handeye.lab.arm import ArmParams
from handeye.lab.scene import BUILTIN, Scene, Target, parse_scene
from lab_helpers import lab_settings


def assert_same_scene(a: Scene, b: Scene) -> None:
    """Every field but ``source`` equal (the source says where the text came from)."""
    for f in fields(Scene):
        if f.name != "source":
            assert getattr(a, f.name) == getattr(b, f.name), f.name


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_round_trip(scenes, name):
    """parse_scene(scene.to_toml()) equals each built-in scene, field by field."""
    scene = scenes[name]
    again = parse_scene(scene.to_toml(), source="again.toml")
    assert_same_scene(scene, again)
    assert again.source == "again.toml"
    assert again == replace(scene, source="again.toml")


def test_round_trip_is_a_fixed_point(scenes):
    """Writing a re-read scene gives the same text again."""
    text = scenes["problem3"].to_toml()
    assert parse_scene(text).to_toml() == text


def test_cleared_round_trip(scenes):
    """A scene without obstacles (the cleared bench) round-trips too."""
    cleared = scenes["problem1"].cleared()
    assert cleared.obstacles == () and cleared.name == "problem1 (cleared)"
    assert_same_scene(cleared, parse_scene(cleared.to_toml()))


# Every target drawn here is reachable: over the whole range the nearest free lattice
# fingertip is at most 2.8 mm from the centre, below the smallest radius (4 mm). Quotes,
# backslashes and DEL are left out of the descriptions: to_toml does not escape them
# (see test_round_trip_escapes_strings).
@lab_settings
@given(
    cx=st.floats(240.0, 262.0),
    cy=st.floats(50.0, 70.0),
    radius=st.floats(4.0, 25.0),
    dx=st.floats(-10.0, 5.0),
    description=st.text(st.characters(min_codepoint=32, max_codepoint=0x2FFF, exclude_characters='"\\', exclude_categories=("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp", "Zs"),
                                      include_characters=" "), max_size=40),  # printable text (str.isprintable), spaces
)
def test_round_trip_preserves_floats_exactly(scenes, cx, cy, radius, dx, description):
    """Arbitrary float coordinates and plain-text descriptions come back bit for bit."""
    base = scenes["problem1"]
    block = tuple((x + dx if x == 205.0 else x, y) for x, y in base.obstacles[0])
    scene = replace(base, target=Target((cx, cy), radius), obstacles=(block,), description=description)
    assert_same_scene(scene, parse_scene(scene.to_toml()))


def test_round_trip_keeps_link_width(scenes):
    """A scene with a non-default link width keeps it through to_toml and parse_scene."""
    scene = replace(scenes["problem1"], arm=replace(ArmParams(), link_width=10.0))
    assert parse_scene(scene.to_toml()).arm.link_width == 10.0


@pytest.mark.parametrize(
    "field, value",
    [("description", 'a "quoted" word'), ("description", r"C:\lab\scene"), ("description", "two\nlines"), ("name", 'the "best" scene')],
    ids=["quote", "backslash", "newline", "quoted-name"],
)
def test_round_trip_escapes_strings(scenes, field, value):
    """Names and descriptions parse_scene can read (quotes, backslashes, newlines) survive to_toml."""
    scene = replace(scenes["problem1"], **{field: value})
    assert getattr(parse_scene(scene.to_toml()), field) == value


def test_tab_in_description_round_trips(scenes):
    """A tab, which TOML allows raw in a basic string, survives to_toml."""
    scene = replace(scenes["problem1"], description="tab\there")
    assert parse_scene(scene.to_toml()).description == "tab\there"
