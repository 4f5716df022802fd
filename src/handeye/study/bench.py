"""The lab's bench as the command line uses it: its scenes (load, list) and an emulated SSC-32 driving its
arm. The lab owns the scenes' format and their ground truth; the commands reach it through this module and
the Rig seam (:mod:`handeye.study.rig`, which makes the lab's robots), never directly."""

from handeye.lab.emulator import EmulatedSSC32
from handeye.lab.scene import BUILTIN, Scene, SceneError, list_scenes, load_scene

__all__ = ["BUILTIN", "EmulatedSSC32", "Scene", "SceneError", "list_scenes", "load_scene"]
