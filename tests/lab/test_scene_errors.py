"""Bad scene input: every case is a SceneError naming the file and the key, and via the CLI exit 2, one line on stderr, no traceback."""

from __future__ import annotations

import os
import subprocess

import pytest

from handeye.lab.scene import SceneError, load_scene, parse_scene
from lab_helpers import HANDEYE_EXE, assert_no_traceback, strip_ansi

BLOCK = "[[165.0, 95.0], [205.0, 95.0], [205.0, 290.0], [165.0, 290.0]]"
COLLINEAR = "polygon = [[165.0, 95.0], [185.0, 95.0], [205.0, 95.0]]"
ARM = "links = [150.0, 120.0, 50.0]\nranges = [[0, 180], [-150, 150], [-120, 120]]\nlink_width = 14.0"


def scene_text(
    top: str = 'name = "bad"\ndescription = "a test scene"\ninitial = [90.0, -45.0, -45.0]',
    target: str | None = "center = [250.0, 60.0]\nradius = 12.0",
    obstacles: list[str] | None = None,
    arm: str | None = ARM,
) -> str:
    """A scene's TOML text from its sections (raw TOML); the defaults are a valid copy of problem1."""
    parts = [top, ""]
    if target is not None:
        parts += ["[target]", target, ""]
    for body in [f"polygon = {BLOCK}"] if obstacles is None else obstacles:
        parts += ["[[obstacles]]", body, ""]
    if arm is not None:
        parts += ["[arm]", arm, ""]
    return "\n".join(parts)


def top(**changes: str | None) -> str:
    """The top-level keys with some replaced (raw TOML values) or removed (None)."""
    keys = {"name": '"bad"', "description": '"a test scene"', "initial": "[90.0, -45.0, -45.0]"}
    keys.update(changes)
    return "\n".join(f"{k} = {v}" for k, v in keys.items() if v is not None)


MARKUP = ()  # once xfail: Rich used to swallow bracketed text in the CLI's error line
MARKUP_CRASH = ()

# id, TOML text, the key the error must name, a fragment of the problem
CASES = [
    # unknown keys, at every level
    ("unknown-top", scene_text(top=top(colour='"red"')), "colour", "unknown key"),
    ("unknown-target", scene_text(target='center = [250.0, 60.0]\nradius = 12.0\ncolour = "red"'), "target.colour", "unknown key"),
    ("unknown-obstacle", scene_text(obstacles=[f"polygon = {BLOCK}\nheight = 30.0"]), "obstacles[0].height", "unknown key"),
    ("unknown-second-obstacle", scene_text(obstacles=[f"polygon = {BLOCK}", "polygon = [[300.0, 200.0], [320.0, 200.0], [320.0, 220.0]]\nshape = 1"]), "obstacles[1].shape", "unknown key"),
    ("unknown-arm", scene_text(arm=ARM + "\nspeed = 2.0"), "arm.speed", "unknown key"),
    # wrong types
    ("string-for-number", scene_text(target='center = [250.0, 60.0]\nradius = "12"'), "target.radius", "must be a number, got str"),
    pytest.param("markup-in-value", scene_text(target='center = [250.0, 60.0]\nradius = "[/b]"'), "target.radius", "must be a number, got str '[/b]'", marks=MARKUP_CRASH, id="markup-in-value"),
    ("string-in-vector", scene_text(top=top(initial='["90", -45.0, -45.0]')), "initial[0]", "must be a number, got str"),
    ("number-for-list", scene_text(target="center = 250.0\nradius = 12.0"), "target.center", "must be a list of 2 numbers"),
    ("number-for-initial", scene_text(top=top(initial="90.0")), "initial", "must be a list of 3 numbers"),
    ("bool-for-number", scene_text(target="center = [250.0, 60.0]\nradius = true"), "target.radius", "got bool"),
    ("bool-in-vector", scene_text(top=top(initial="[90.0, true, -45.0]")), "initial[1]", "got bool"),
    ("short-vector", scene_text(top=top(initial="[90.0, -45.0]")), "initial", "must have 3 numbers, got 2"),
    ("table-for-list", scene_text(top=top(initial="{ s = 90.0 }")), "initial", "must be a list"),
    ("number-for-name", scene_text(top=top(name="5")), "name", "non-empty string"),
    ("blank-name", scene_text(top=top(name='"  "')), "name", "non-empty string"),
    ("number-for-description", scene_text(top=top(description="3")), "description", "must be a string"),
    ("number-for-target", scene_text(top=top(target="5"), target=None), "target", "must be a table"),
    pytest.param("number-for-obstacles", scene_text(top=top(obstacles="5"), obstacles=[]), "obstacles", "must be an array of tables ([[obstacles]])", marks=MARKUP, id="number-for-obstacles"),
    ("number-in-obstacles", scene_text(top=top(obstacles="[5]"), obstacles=[]), "obstacles[0]", "must be a table"),
    pytest.param("number-for-polygon", scene_text(obstacles=["polygon = 5"]), "obstacles[0].polygon", "must be a list of [x, y] points", marks=MARKUP, id="number-for-polygon"),
    ("bad-polygon-point", scene_text(obstacles=["polygon = [[165.0, 95.0], [205.0], [205.0, 290.0]]"]), "obstacles[0].polygon[1]", "must have 2 numbers"),
    ("string-polygon-point", scene_text(obstacles=['polygon = [[165.0, 95.0], [205.0, 95.0], ["x", 290.0]]']), "obstacles[0].polygon[2][0]", "must be a number"),
    ("number-for-arm", scene_text(top=top(arm="5"), arm=None), "arm", "must be a table"),
    ("number-for-links", scene_text(arm="links = 150.0"), "arm.links", "must be a list of 3 numbers"),
    pytest.param("number-for-ranges", scene_text(arm="ranges = 180"), "arm.ranges", "must be a list of 3 [low, high] pairs", marks=MARKUP, id="number-for-ranges"),
    ("short-range", scene_text(arm="ranges = [[0, 180], [-150, 150], [-120]]"), "arm.ranges[2]", "must have 2 numbers, got 1"),
    ("string-link-width", scene_text(arm='link_width = "wide"'), "arm.link_width", "must be a number, got str"),
    # bad values
    ("infinite-radius", scene_text(target="center = [250.0, 60.0]\nradius = inf"), "target.radius", "must be finite"),
    ("nan-in-initial", scene_text(top=top(initial="[nan, -45.0, -45.0]")), "initial[0]", "must be finite"),
    ("zero-radius", scene_text(target="center = [250.0, 60.0]\nradius = 0.0"), "target.radius", "must be positive"),
    ("negative-link", scene_text(arm="links = [150.0, 120.0, -50.0]"), "arm.links[2]", "must be positive"),
    ("empty-range", scene_text(arm="ranges = [[0, 180], [150, -150], [-120, 120]]"), "arm.ranges[1]", "low must be below high"),
    ("range-not-whole-steps", scene_text(arm="ranges = [[0, 182], [-150, 150], [-120, 120]]"), "arm.ranges[0]", "whole number of 5-degree steps"),
    ("zero-link-width", scene_text(arm="link_width = 0.0"), "arm.link_width", "must be positive"),
    # missing keys
    ("missing-name", scene_text(top=top(name=None)), "name", "is missing"),
    ("missing-initial", scene_text(top=top(initial=None)), "initial", "is missing"),
    ("missing-target", scene_text(target=None), "target", "is missing"),
    ("missing-center", scene_text(target="radius = 12.0"), "target.center", "is missing"),
    ("missing-radius", scene_text(target="center = [250.0, 60.0]"), "target.radius", "is missing"),
    ("missing-polygon", scene_text(obstacles=[""]), "obstacles[0].polygon", "is missing"),
    # polygons
    ("two-point-polygon", scene_text(obstacles=["polygon = [[165.0, 95.0], [205.0, 95.0]]"]), "obstacles[0].polygon", "needs at least 3 points, got 2"),
    ("empty-polygon", scene_text(obstacles=["polygon = []"]), "obstacles[0].polygon", "needs at least 3 points, got 0"),
    ("bow-tie", scene_text(obstacles=["polygon = [[165.0, 95.0], [205.0, 290.0], [205.0, 95.0], [165.0, 290.0]]"]), "obstacles[0].polygon", "crosses itself"),
    ("bow-tie-second", scene_text(obstacles=[f"polygon = {BLOCK}", "polygon = [[-50.0, 200.0], [-20.0, 260.0], [-20.0, 200.0], [-50.0, 260.0]]"]), "obstacles[1].polygon", "crosses itself"),
    # (the wording for this one is wrong, see test_collinear_polygon_message)
    ("collinear-polygon", scene_text(obstacles=[COLLINEAR]), "obstacles[0].polygon", ""),
    # the initial pose
    ("initial-collides", scene_text(top=top(initial="[45.0, 0.0, 0.0]")), "initial", "collides with obstacles[0]"),
    ("initial-shoulder-out-of-range", scene_text(top=top(initial="[185.0, -45.0, -45.0]")), "initial[0]", "outside the joint range [0, 180]"),
    ("initial-elbow-out-of-range", scene_text(top=top(initial="[90.0, -155.0, -45.0]")), "initial[1]", "outside the joint range [-150, 150]"),
    ("initial-off-lattice", scene_text(top=top(initial="[92.0, -45.0, -45.0]")), "initial[0]", "not on the 5-degree lattice"),
    ("initial-wrist-off-lattice", scene_text(top=top(initial="[90.0, -45.0, -42.5]")), "initial[2]", "not on the 5-degree lattice"),
    ("initial-off-custom-lattice", scene_text(top=top(initial="[90.0, -45.0, -45.0]"), arm="ranges = [[2, 182], [-150, 150], [-120, 120]]"), "initial[0]", "lattice of the joint range starting at 2"),
    ("initial-out-of-view", scene_text(top=top(initial="[90.0, 0.0, 0.0]")), "initial", "puts the fingertip at (0.0, 320.0), outside the camera's view"),
    # the target
    ("target-beyond-reach", scene_text(target="center = [370.0, 280.0]\nradius = 5.0"), "target", "is nowhere reachable"),
    # problem3 with its left opening closed: the target is on the lattice only for poses through the wall
    ("target-only-through-obstacle", scene_text(top=top(initial="[0.0, 70.0, -45.0]"), target="center = [120.0, 240.0]\nradius = 12.0", obstacles=[f"polygon = [[{a}, 165.0], [{b}, 165.0], [{b}, 180.0], [{a}, 180.0]]" for a, b in ((-60.0, 10.0), (10.0, 70.0), (70.0, 190.0), (250.0, 380.0))]), "target", "is nowhere reachable"),
    ("target-out-of-view", scene_text(target="center = [400.0, 0.0]\nradius = 12.0"), "target.center", "outside the camera's view"),
    # arms whose joints vision's naming rules misname (a new user's: eye-test misnamed 35 and 26 of 300 poses)
    ("arm-long-finger", scene_text(target="center = [200.0, 100.0]\nradius = 12.0", obstacles=[], arm="links = [150.0, 60.0, 90.0]"), "arm",
     "would make vision misname its joints at 18.0% of the poses the camera sees (the elbow comes as near the fingertip as the wrist"),
    ("arm-short", scene_text(target="center = [80.0, 60.0]\nradius = 10.0", obstacles=[], arm="links = [70.0, 60.0, 40.0]"), "arm",
     "(another joint comes as near the view's bottom-left corner as the shoulder"),
    # the start's fingertip 1 mm from the target's rim: vision refuses the frame (the arm touches the target)
    ("initial-beside-target", scene_text(target="center = [161.0, 234.85]\nradius = 12.0", obstacles=[]), "initial", "puts the arm within 3 mm of the target (its fingertip"),
    # a wall 1 mm thick: the camera drew no pixel of it, so the simulator let the arm through where the robot hit it
    ("obstacle-too-thin", scene_text(target="center = [280.0, 150.0]\nradius = 12.0", obstacles=["polygon = [[220.0, 100.0], [221.0, 100.0], [221.0, 250.0], [220.0, 250.0]]"]),
     "obstacles[0].polygon", "is thinner than 4 mm over 150 mm\u00b2 of its part in view"),
    # in view, and reached by 81 collision-free poses, each with the wrist below the view (a new user's scene)
    ("target-reached-only-out-of-view", scene_text(target="center = [-50.0, -30.0]\nradius = 9.0", obstacles=[]), "target", "is reachable only with a joint outside the camera's view"),
    ("name-with-escape", scene_text(top=top(name='"ctl\\u001b[31mred"')), "name", "must be printable text"),
    ("description-with-bell", scene_text(top=top(description='"ring\\u0007"')), "description", "must be printable text"),
    # the start pose puts the fingertip (134.9, 234.9), or a link, over the target: the camera would see it hidden
    ("start-tip-over-target", scene_text(target="center = [134.85, 234.85]\nradius = 12.0", obstacles=[]), "initial", "puts the arm over the target"),
    ("start-link-over-target", scene_text(target="center = [40.0, 190.0]\nradius = 6.0", obstacles=[]), "initial", "puts the arm over the target (its forearm"),
    ("obstacle-on-target", scene_text(target="center = [185.0, 120.0]\nradius = 12.0"), "obstacles[0]", "overlaps the target"),
    # the centre in view, the disc not: vision would read a cut, shifted target
    ("target-disc-past-view", scene_text(target="center = [250.0, 60.0]\nradius = 200.0"), "target.radius", "200 mm takes the target disc (x 50 to 450, y -140 to 260 mm) past the camera's view"),
    ("target-disc-over-the-edge", scene_text(target="center = [372.0, 60.0]\nradius = 12.0"), "target.radius", "past the camera's view"),
    # the size limits
    ("too-many-obstacles", scene_text(obstacles=["polygon = [[-50.0, 250.0], [-49.0, 250.0], [-49.0, 251.0]]"] * 1001), "obstacles", "1,001 obstacles; a scene may have at most 1,000"),
    ("too-many-points", scene_text(obstacles=["polygon = [" + ", ".join(f"[{-50.0 + 1e-3 * i}, {250.0 + 1e-6 * i * i}]" for i in range(10_001)) + "]"]), "obstacles[0].polygon", "10,001 points; a scene may have at most 10,000 in all"),
    # numbers too large to use (issue 15's new-user trial): an integer past a float's range, an obstacle's point
    # gigabytes of 1-mm edge steps away, a far point beyond the view's 10 m surround
    ("huge-integer", scene_text(target="center = [250.0, 60.0]\nradius = 99999999999999999999"), "target.radius", "99999999999999999999 is too large"),
    ("huge-integer-in-vector", scene_text(top=top(initial="[90, -45, 99999999999999999999]")), "initial[2]", "is too large"),
    ("huge-obstacle-point", scene_text(obstacles=["polygon = [[300.0, 200.0], [1e10, 200.0], [300.0, 1e10]]"]), "obstacles[0].polygon[1][0]", "10000000000.0 is too large"),
    ("overflowing-obstacle", scene_text(obstacles=["polygon = [[-1e308, -1e308], [1e308, -1e308], [0.0, 1e308]]"]), "obstacles[0].polygon[0][0]", "is too large"),
    ("far-obstacle-point", scene_text(obstacles=["polygon = [[300.0, 200.0], [1e5, 200.0], [300.0, 1e5]]"]), "obstacles[0].polygon[1]", "(100000, 200) is more than 10000 mm from the camera's view"),
    # not TOML at all
    ("not-toml", "this is not TOML, it is prose.\n", "", "is not valid TOML"),
    ("duplicate-key", scene_text(top=top() + '\nname = "again"'), "", "is not valid TOML"),
]


def _id(case) -> str:
    return case.id if hasattr(case, "id") else case[0]


def _values(case):
    return case.values if hasattr(case, "values") else case


@pytest.mark.parametrize("case_id, text, key, problem", [_values(c) for c in CASES], ids=[_id(c) for c in CASES])
def test_parse_scene_rejects(case_id, text, key, problem):
    """parse_scene raises SceneError whose message names the source file, the key and the problem."""
    with pytest.raises(SceneError) as info:
        parse_scene(text, source="scenes/bad.toml")
    exc = info.value
    assert exc.source == "scenes/bad.toml"
    assert exc.key == key
    assert problem in exc.problem
    expected_prefix = f"scenes/bad.toml: {key}: " if key else "scenes/bad.toml: "
    assert str(exc).startswith(expected_prefix)
    assert problem in str(exc)


def test_collinear_polygon_message():
    """A polygon whose points are in a line is reported as having no area, not as crossing itself."""
    with pytest.raises(SceneError, match="has no area"):
        parse_scene(scene_text(obstacles=[COLLINEAR]), source="bad.toml")


def test_a_target_beside_the_fingertip_triangle_is_taken():
    """The start-pose check is the camera's drawing: a target off the fingertip's triangle by 3.8 mm (partly inside
    the tip's circle, outside the triangle) loads; one over a corner of the triangle is refused, naming the
    fingertip. (1.1 mm off, as this test had it, is refused now: vision takes the arm within 2 px for touching.)"""
    near = scene_text(target="center = [134.85, 250.0]\nradius = 3.0", obstacles=[])  # the triangle passes 3.8 mm below it
    assert parse_scene(near).target.center == (134.85, 250.0)
    with pytest.raises(SceneError, match=r"puts the arm over the target \(its fingertip"):
        parse_scene(scene_text(target="center = [134.85, 217.35]\nradius = 10.0", obstacles=[]))  # over the lower corner


def test_base_scene_is_valid():
    """The text the bad cases are made from is itself a valid scene (so each case fails for its own reason)."""
    scene = parse_scene(scene_text(), source="good.toml")
    assert scene.name == "bad" and scene.initial == (90.0, -45.0, -45.0) and len(scene.obstacles) == 1


@pytest.mark.parametrize("case_id, text, key, problem", CASES)
def test_cli_rejects(tmp_path, run_cli, case_id, text, key, problem):
    """`handeye scene show FILE` on a bad scene exits 2 with exactly the SceneError message on stderr, nothing on stdout, no traceback."""
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert info.value.key == key and str(path) in str(info.value)
    result = run_cli("scene", "show", path)
    assert result.exit_code == 2
    assert_no_traceback(result)
    assert result.stdout == ""
    assert result.stderr == f"error: {info.value}\n"


def test_cli_render_rejects_bad_scene_without_writing(tmp_path, run_cli):
    """`scene render` on a bad scene exits 2 with the message and writes no image."""
    path = tmp_path / "bad.toml"
    path.write_text(scene_text(top=top(colour='"red"')), encoding="utf-8")
    out = tmp_path / "out.png"
    result = run_cli("scene", "render", path, "-o", out)
    assert result.exit_code == 2
    assert_no_traceback(result)
    assert result.stderr == f"error: {path}: colour: unknown key (allowed: arm, description, initial, name, obstacles, target)\n"
    assert not out.exists()


def test_cli_show_json_rejects_bad_scene(tmp_path, run_cli):
    """`scene show FILE --json` fails the same way: exit 2, message on stderr, no JSON on stdout."""
    path = tmp_path / "bad.toml"
    path.write_text(scene_text(top=top(initial="[92.0, -45.0, -45.0]")), encoding="utf-8")
    result = run_cli("scene", "show", path, "--json")
    assert result.exit_code == 2 and result.stdout == ""
    assert f"{path}: initial[0]: 92 is not on the 5-degree lattice" in result.stderr


# -- files that cannot be read --------------------------------------------------


def test_missing_file(tmp_path, run_cli):
    """A missing scene file is a SceneError naming the file (and the built-in names), exit 2 via the CLI."""
    path = tmp_path / "nowhere.toml"
    with pytest.raises(SceneError, match="no such scene file") as info:
        load_scene(path)
    assert info.value.source == str(path) and str(path) in str(info.value)
    assert "problem1" in str(info.value)
    result = run_cli("scene", "show", path)
    assert result.exit_code == 2
    assert_no_traceback(result)
    assert result.stderr == f"error: {info.value}\n"


def test_unknown_builtin_name(run_cli):
    """A name that is neither a built-in scene nor a file is reported as a missing file, exit 2."""
    result = run_cli("scene", "show", "problem9")
    assert result.exit_code == 2
    assert_no_traceback(result)
    assert result.stderr.startswith("error: problem9: no such scene file")


def test_directory_instead_of_file(tmp_path, run_cli):
    """A directory given as a scene is a SceneError naming it, exit 2 via the CLI."""
    with pytest.raises(SceneError, match="is a directory") as info:
        load_scene(tmp_path)
    assert info.value.source == str(tmp_path)
    result = run_cli("scene", "show", tmp_path)
    assert result.exit_code == 2 and result.stderr == f"error: {info.value}\n"
    assert_no_traceback(result)


def test_binary_file(tmp_path, run_cli):
    """A file that is not UTF-8 text is a SceneError, exit 2 via the CLI: a picture's bytes (PNG's signature here)
    named as a picture, other bytes as a file that cannot be read."""
    path = tmp_path / "image.toml"
    for data, words in ((b"\x89PNG\r\n\x1a\n\xff\xfe\x00\x00", "holds a PNG picture under a .toml name"), (b"\x00\xff\xfe\x00\x00", "cannot be read")):
        path.write_bytes(data)
        with pytest.raises(SceneError, match=words) as info:
            load_scene(path)
        assert info.value.source == str(path)
        result = run_cli("scene", "show", path)
        assert result.exit_code == 2
        assert_no_traceback(result)
        assert result.stderr.startswith(f"error: {path}: {words}")


def test_cli_message_keeps_bracketed_path(tmp_path, run_cli):
    """The error line quotes the file's path exactly, even when a folder is named like '[old]'."""
    folder = tmp_path / "[old]"
    folder.mkdir()
    path = folder / "bad.toml"
    path.write_text(scene_text(top=top(colour='"red"')), encoding="utf-8")
    result = run_cli("scene", "show", path)
    assert result.exit_code == 2
    assert str(path) in result.stderr


# -- the real executable ----------------------------------------------------------


def _run_exe(*args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "TTY_COMPATIBLE")}
    env["NO_COLOR"] = "1"
    return subprocess.run([str(HANDEYE_EXE), *map(str, args)], capture_output=True, text=True, env=env, timeout=60)


@pytest.mark.parametrize(
    "name, text, expected",
    [
        ("unknown.toml", scene_text(arm=ARM + "\nspeed = 2.0"), "arm.speed: unknown key (allowed: link_width, links, ranges)"),
        ("prose.toml", "not toml at all\n", ": is not valid TOML"),
        (None, None, ": no such scene file"),
    ],
    ids=["unknown-key", "not-toml", "missing-file"],
)
def test_executable_rejects(tmp_path, name, text, expected):
    """The installed `handeye scene show FILE` exits 2 with one error line on stderr and no traceback."""
    path = tmp_path / (name or "missing.toml")
    if text is not None:
        path.write_text(text, encoding="utf-8")
    proc = _run_exe("scene", "show", path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stdout + proc.stderr
    assert proc.stdout == ""
    stderr = strip_ansi(proc.stderr)
    assert stderr.count("\n") == 1 and stderr.startswith(f"error: {path}")
    assert expected in stderr


def test_executable_survives_markup_in_bad_value(tmp_path):
    """A bad value that looks like a Rich closing tag is still reported as one error line with exit 2, not a traceback."""
    path = tmp_path / "tag.toml"
    path.write_text(scene_text(target='center = [250.0, 60.0]\nradius = "[/b]"'), encoding="utf-8")
    proc = _run_exe("scene", "show", path)
    assert "Traceback" not in proc.stdout + proc.stderr
    assert proc.returncode == 2
    assert strip_ansi(proc.stderr) == f"error: {path}: target.radius: must be a number, got str '[/b]'\n"


def test_a_scene_file_over_1_mb_is_refused_before_it_is_read(tmp_path, run_cli):
    """The 1 MB limit names the file, its size and the limit; the file is not parsed (a 17 MB scene used to run for minutes in silence)."""
    path = tmp_path / "huge.toml"
    path.write_text(scene_text() + "# " + "x" * 1_000_000 + "\n", encoding="utf-8")
    with pytest.raises(SceneError, match="a scene file may be at most 1,000,000 bytes") as info:
        load_scene(path)
    assert info.value.source == str(path) and f"{path.stat().st_size:,} bytes" in str(info.value)
    result = run_cli("scene", "show", path)
    assert result.exit_code == 2 and result.stderr == f"error: {info.value}\n"


@pytest.mark.parametrize("command", [("eye-test",), ("scene", "show"), ("calibrate",)])
def test_a_picture_where_a_scene_is_needed(tmp_path, run_cli, command):
    """`eye-test picture.png` says it needs a scene (a built-in name or a TOML file), not that UTF-8 decoding failed."""
    picture = tmp_path / "picture.png"
    picture.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64))
    result = run_cli(*command, picture)
    assert result.exit_code == 2
    assert_no_traceback(result)
    assert result.stderr == f"error: {picture}: is a picture; this needs a scene: a built-in name (problem1, problem2, problem3) or a TOML scene file\n"


def test_a_scene_file_with_a_byte_order_mark_reads_as_without(tmp_path):
    """A UTF-8 byte-order mark (some editors write one) is not TOML, nor part of the scene: the file reads as without it."""
    plain = tmp_path / "plain.toml"
    plain.write_text(scene_text(), encoding="utf-8")
    marked = tmp_path / "marked.toml"
    marked.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    a, b = load_scene(plain), load_scene(marked)
    assert (a.name, a.initial, a.target, a.obstacles, a.arm) == (b.name, b.initial, b.target, b.obstacles, b.arm)


def test_a_far_obstacle_within_the_surround_is_taken(tmp_path):
    """An obstacle reaching 9 m past the view (inside the 10 m surround) is a scene like any other."""
    scene = parse_scene(scene_text(obstacles=[f"polygon = {BLOCK}", "polygon = [[300.0, 250.0], [9000.0, 250.0], [300.0, 9000.0]]"]))
    assert len(scene.obstacles) == 2


def test_a_wall_4_mm_or_more_thick_is_a_wall_and_a_thin_part_out_of_view_does_not_count():
    """The thickness rule's other side: a 5 mm wall (its four corners' rounding is all the opening takes), and a
    1 mm sliver that lies wholly outside the camera's view beside a thick block, are accepted."""
    from handeye.lab.scene import _thin_area

    assert _thin_area(((220.0, 100.0), (225.0, 100.0), (225.0, 250.0), (220.0, 250.0))) < 4.0
    assert _thin_area(((400.0, 100.0), (401.0, 100.0), (401.0, 250.0), (400.0, 250.0))) == 0.0
    parse_scene(scene_text(target="center = [280.0, 150.0]\nradius = 12.0", obstacles=["polygon = [[220.0, 100.0], [225.0, 100.0], [225.0, 250.0], [220.0, 250.0]]"]), "ok.toml")
    # a block 162 mm thick whose top edge lies 2 mm inside the view: the view cuts a sliver of it, not a thin wall (a review's case)
    assert _thin_area(((-300.0, -200.0), (600.0, -200.0), (600.0, -38.0), (-300.0, -38.0))) < 4.0


def test_a_picture_under_another_name_is_named_as_a_picture(tmp_path):
    """A PNG saved as fake.txt, given where a scene goes, said "'utf-8' codec can't decode"; now it names the
    picture's kind and the suffix to give it. Text that is not UTF-8 is still "cannot be read", and says so without the codec's words."""
    import cv2
    import numpy as np

    fake = tmp_path / "fake.txt"
    fake.write_bytes(cv2.imencode(".png", np.zeros((4, 4, 3), np.uint8))[1].tobytes())
    with pytest.raises(SceneError, match=r"holds a PNG picture under a \.txt name: name it \.png to give it as a frame"):
        load_scene(fake)
    gif = tmp_path / "anim.toml"  # a GIF is no camera frame: "name it .gif" would send it back here
    gif.write_bytes(b"GIF89a" + bytes(20) + b"\xff")
    with pytest.raises(SceneError, match="cannot be read"):
        load_scene(gif)
    latin = tmp_path / "latin.toml"
    latin.write_bytes("name = \"caf\xe9\"".encode("latin-1"))
    with pytest.raises(SceneError, match="cannot be read: not UTF-8 TOML text: byte 0xe9 at line 1, column 12 is not UTF-8"):
        load_scene(latin)


def test_the_default_arm_is_named_right_at_every_pose_in_view():
    """Scene loading skips the naming check for the default arm: its share of misnamed poses is 0."""
    from handeye.lab.arm import ArmParams
    from handeye.lab.scene import misnamed_share

    assert misnamed_share(ArmParams()) == (0.0, 0.0)
