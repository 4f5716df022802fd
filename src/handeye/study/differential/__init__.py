"""Differential testing of the robot's controller against the simulator.

The robot's interpreter (:mod:`handeye.act`, which knows the world only
through the :class:`handeye.robot.Robot` interface and its camera) and the
simulator (:mod:`handeye.simulator.execute`, a walk over a
:class:`~handeye.simulator.world.SimWorld`'s arrays) implement one semantics
(docs/semantics.md) twice. Two tools compare them:

- :func:`differential`: the same programs through both, on a
  :class:`WorldRobot`, a robot whose steps, refusals and camera frames come
  from a simulator world, so that any difference is a difference of the two
  interpreters and must not exist. The robot refuses a step exactly where the
  world does: at the joint ranges (``at_limit``), and by contact where the
  world's collide bit or blocked edge says. Into a pose out of view or unknown
  it moves, and its next frame reads as out of view (a joint within the view
  margin, or no arm at all), so that the controller steps back, as on the real
  robot. Its frames draw the arm where the table puts it, in a form that
  vision reads back exactly (see :func:`build_harness`): the controller's
  target, obstacles, fingertip, distances and ``see?`` are the world's to the
  bit.
- :func:`ideal_gap`: the same programs on the lab's ideal robot (perfect
  servos, noiseless camera) and in the simulator of the scene (the table's
  world and the fitted model's): how often the runs part, and where first.

The study layer may import the lab; vision, the simulator and the GP never do.
"""

