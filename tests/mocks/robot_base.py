"""What the mock robots share: the pose they hold, and nothing to connect to."""

from __future__ import annotations

from heven.core import Pose2D


class HeldPose:
    """A mock robot's `pose` (held in `_pose`) and its no-op `connect` / `disconnect`."""

    _pose: Pose2D

    @property
    def pose(self) -> Pose2D:
        return self._pose

    def connect(self) -> None:
        pass

    def disconnect(self) -> None:
        pass
