"""The lab's camera, robot, contact geometry and vision as they were before the
speed work (commit 12b42e5), kept verbatim as the reference the fast path is
tested against."""
