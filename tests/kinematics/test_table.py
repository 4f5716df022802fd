"""The look-up table: its sweep, what it marks unknown, determinism, its file
and its cache."""

import functools
import os
from dataclasses import replace

import numpy as np
import pytest

from handeye.kinematics import table as table_module
from handeye.kinematics.model import fit_model
from handeye.kinematics.table import LookupTable, TableError, _chunk_plan, calibrate, load_cached, serpentine
from handeye.lab.arm import ArmParams, ServoParams
from handeye.lab.camera import CameraParams
from handeye.lab.robot import LabRobot
from handeye.lab.scene import Scene, Target, load_scene
from handeye.robot import STEP_DEGREES
from handeye.study.rig import Rig, table_for

SMALL = ((30.0, 60.0), (-30.0, 30.0), (-30.0, 30.0))  # 7 x 13 x 13 poses


def small_scene(obstacles=()) -> Scene:
    return Scene("small", "a small arm range", (45.0, 0.0, 0.0), Target((250.0, 60.0), 12.0), tuple(obstacles), ArmParams(ranges=SMALL))


def small_table(seed=0, workers=1, repeats=2, scene=None, **kwargs) -> LookupTable:
    scene = scene or small_scene()
    make = functools.partial(LabRobot, scene, CameraParams(), ServoParams())
    return calibrate(make, scene.arm.ranges, repeats=repeats, seed=seed, workers=workers, **kwargs)


class CountingRobot:
    """Wraps a LabRobot and records every command, to check the sweep's order."""

    log: list = []

    def __init__(self, scene, seed):
        self.inner = LabRobot(scene, seed=seed)

    joint_ranges = property(lambda self: self.inner.joint_ranges)
    commanded = property(lambda self: self.inner.commanded)

    def reset(self, pose):
        CountingRobot.log.append(("reset", tuple(pose)))
        self.inner.reset(pose)

    def step(self, joint, direction):
        CountingRobot.log.append(("step", int(joint), direction))
        return self.inner.step(joint, direction)

    def capture(self):
        return self.inner.capture()


def counting_factory(scene, seed=None):
    return CountingRobot(scene, seed)


def test_serpentine_moves_one_step_at_a_time():
    """Consecutive elbow-wrist pairs of the serpentine differ by one step of one joint, and all are visited once."""
    order = list(serpentine((5, 4)))
    assert len(order) == len(set(order)) == 20
    for a, b in zip(order, order[1:]):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1


def test_chunks_join_end_to_start():
    """Each chunk of the plan starts one shoulder step from where the previous one ended, over all repeats."""
    shape = (4, 3, 5)
    plan = _chunk_plan(shape, 3)
    assert len(plan) == 12
    ends = []
    for k, i, backwards in plan:
        order = list(serpentine(shape[1:]))
        if backwards:
            order.reverse()
        ends.append(((i,) + order[0], (i,) + order[-1]))
    for (_, end), (start, _) in zip(ends, ends[1:]):
        assert sum(abs(a - b) for a, b in zip(end, start)) <= 1


def test_sweep_steps_are_single_joint_single_step_and_moves_are_counted():
    """The sweep sends only one-step commands, and reports as many moves as one robot would make."""
    CountingRobot.log = []
    scene = small_scene()
    table = calibrate(functools.partial(counting_factory, scene), SMALL, repeats=2, workers=1)
    steps = [entry for entry in CountingRobot.log if entry[0] == "step"]
    assert all(entry[2] in (-1, 1) for entry in steps)
    chunks = 2 * 7
    assert table.moves == len(steps) + chunks - 1 == 2 * 7 * 13 * 13 - 1


def test_every_pose_in_view_is_known_and_close_to_ground_truth():
    """In the empty workspace every pose with the whole arm in view is read, close to where the camera sees the arm on average."""
    from handeye.lab.camera import Camera
    from handeye.grading.groundtruth import expected_pixels

    table = small_table()
    grid = np.stack(np.meshgrid(*table.axes(), indexing="ij"), -1)
    camera = Camera()
    truth = expected_pixels(small_scene(), camera, ServoParams(), grid)
    in_view = camera.in_view(truth, 10).all(-1)
    assert in_view.sum() > 500
    assert table.known[in_view].all()
    assert not table.known[~camera.in_view(truth, 0).all(-1)].any()
    error = np.linalg.norm(table.all_joints()[table.known] - truth[table.known], axis=-1)
    assert np.median(error) < 0.8
    assert error.max() < 2.5


def test_poses_the_arm_cannot_take_are_unknown_never_guessed():
    """With a block in the range, the poses that touch it are NaN in the table, the free ones known."""
    block = ((230.0, 40.0), (280.0, 40.0), (280.0, 90.0), (230.0, 90.0))
    scene = small_scene([block])
    table = small_table(scene=scene)
    from handeye.lab.scene import free_poses

    from handeye.lab.camera import Camera
    from handeye.grading.groundtruth import expected_pixels

    from handeye.lab import world
    from handeye.lab.scene import lattice_poses

    blocked = ~free_poses(scene)
    # the servos' error moves the boundary by a fraction of a degree: poses that
    # touch the block even with links 4 mm thinner are surely refused
    deep = world.colliding(scene.arm.joints(lattice_poses(scene.arm)), world.obstacle_geometries(scene.obstacle_arrays()), scene.arm.link_width / 2 - 4)
    assert deep.sum() > 5
    assert not table.known[deep].any()
    assert table.known[blocked].mean() < 0.25
    grid = np.stack(np.meshgrid(*table.axes(), indexing="ij"), -1)
    in_view = Camera().in_view(expected_pixels(scene, Camera(), ServoParams(), grid), 10).all(-1)
    assert table.known[~blocked & in_view].mean() > 0.95


class BlindRobot(LabRobot):
    """A LabRobot whose camera shows a blank bench at one pose."""

    def capture(self):
        if self.commanded == (60.0, -20.0, -10.0):
            frame = super().capture()
            frame[:] = 190
            return frame
        return super().capture()


def test_a_pose_vision_cannot_read_is_unknown():
    """Where vision fails in every repeat the pose is NaN; its neighbours are known."""
    scene = small_scene()
    make = functools.partial(BlindRobot, scene, CameraParams(), ServoParams())
    table = calibrate(make, SMALL, repeats=2)
    index = table.index((60.0, -20.0, -10.0))
    assert not table.known[index]
    assert table.readable[index] == 0
    assert table.known[table.index((60.0, -20.0, -5.0))]


def test_same_seed_same_table_whatever_the_workers():
    """The table is bit-identical for the same seed with 1 and 2 workers, and differs with another seed."""
    a = small_table(seed=4, workers=1)
    b = small_table(seed=4, workers=2)
    c = small_table(seed=5, workers=1)
    np.testing.assert_array_equal(a.points, b.points)
    assert a.content_hash() == b.content_hash()
    assert not np.array_equal(a.points, c.points, equal_nan=True)


def test_save_and_load_round_trip(tmp_path):
    """A saved table loads back equal, metadata included."""
    table = small_table(rig={"name": "test"})
    path = table.save(tmp_path / "t.npz")
    loaded = LookupTable.load(path)
    np.testing.assert_array_equal(loaded.points, table.points)
    assert loaded.metadata() == table.metadata()
    assert loaded.content_hash() == table.content_hash()


def test_truncated_file_is_refused(tmp_path):
    """A file cut short is refused with its name, never read."""
    path = small_table().save(tmp_path / "t.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(TableError, match="t.npz"):
        LookupTable.load(path)


def test_edited_contents_fail_the_hash(tmp_path):
    """A table whose numbers were changed behind its hash is refused."""
    table = small_table()
    path = table.save(tmp_path / "t.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["points"] = arrays["points"] + 1.0
    np.savez(path, **arrays)
    with pytest.raises(TableError, match="hash"):
        LookupTable.load(path)


def test_interrupted_save_leaves_the_old_file(tmp_path, monkeypatch):
    """If saving dies before the rename, the old table is intact and no partial file is left."""
    old = small_table(seed=1)
    path = old.save(tmp_path / "t.npz")
    new = small_table(seed=2)

    def crash(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(table_module.os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        new.save(path)
    monkeypatch.undo()
    assert LookupTable.load(path).content_hash() == old.content_hash()
    assert [p.name for p in tmp_path.iterdir()] == ["t.npz"]


def test_cache_is_used_then_rebuilt_when_corrupt_or_stale(tmp_path, monkeypatch):
    """table_for builds once, loads the second time, and rebuilds a corrupt cache; a table for another rig is stale."""
    monkeypatch.setenv("HANDEYE_CACHE", str(tmp_path))
    scene = small_scene()
    first, path, built = table_for(scene, Rig(), repeats=1, workers=1)
    assert built and path.exists()
    second, _, built = table_for(scene, Rig(), repeats=1, workers=1)
    assert not built and second.content_hash() == first.content_hash()
    path.write_bytes(b"garbage")
    third, _, built = table_for(scene, Rig(), repeats=1, workers=1)
    assert built and third.content_hash() == first.content_hash()
    other = Rig(servo=ServoParams.ideal()).description(scene.cleared())
    table, why = load_cached(path, other, scene.arm.ranges, STEP_DEGREES, 1)
    assert table is None and "stale" in why


def test_model_fits_an_affine_camera_exactly():
    """Through a camera straight overhead with no lens distortion and ideal servos the model is exact: links (150, 120, 50), sub-pixel residual."""
    scene = small_scene()
    overhead = CameraParams(position=(160.0, 125.0, 900.0), look_at=(160.0, 125.0001), distortion=(0, 0, 0, 0, 0), focal=600.0)
    make = functools.partial(LabRobot, scene, overhead, ServoParams.ideal())
    table = calibrate(make, SMALL, repeats=1)
    model = fit_model(table)
    np.testing.assert_allclose(model.links, (150.0, 120.0, 50.0), rtol=0.01)
    np.testing.assert_allclose(model.offsets, 0.0, atol=0.5)
    assert model.rms_px < 0.3


def test_a_file_that_is_no_table_is_named_so(tmp_path):
    """A picture, a text file or a foreign .npz given as a table: "not a handeye look-up table", not numpy's allow_pickle advice; a folder is named a folder."""
    import cv2

    picture = tmp_path / "picture.png"
    cv2.imwrite(str(picture), np.zeros((4, 4, 3), np.uint8))
    foreign = tmp_path / "other.npz"
    np.savez(foreign, x=np.arange(3))
    for path in (picture, foreign):
        with pytest.raises(TableError) as info:
            LookupTable.load(path)
        assert str(info.value).startswith(f"{path}: not a handeye look-up table") and "pickle" not in str(info.value)
    with pytest.raises(TableError, match="is a folder, not a look-up table file"):
        LookupTable.load(tmp_path)


def test_table_option_given_a_picture_exits_2_before_any_work(tmp_path):
    """`--table picture.png`: one line, exit 2, no word of pickles."""
    import cv2
    from typer.testing import CliRunner

    from handeye.cli import app

    picture = tmp_path / "picture.png"
    cv2.imwrite(str(picture), np.zeros((4, 4, 3), np.uint8))
    done = CliRunner().invoke(app, ["run", "s+", "problem1", "--table", str(picture)])
    assert done.exit_code == 2 and done.stderr == f"error: {picture}: not a handeye look-up table (one is an .npz file written by `handeye calibrate -o FILE`)\n"
