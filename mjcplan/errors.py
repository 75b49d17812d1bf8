"""Exception types of mjcplan.

Every error a user can cause (a bad scene file, a malformed pose, an out-of-range parameter) raises a
subclass of :class:`MjcplanError` whose message is one line: what is wrong, and what to do about it.
The CLI prints that line and exits non-zero; it never shows a traceback for these.
"""


class MjcplanError(Exception):
    """Base class of every user-facing mjcplan error."""


class SceneError(MjcplanError, ValueError):
    """A scene file is missing, malformed, or breaks the scene contract (GUIDE §2)."""


class PoseError(MjcplanError, ValueError):
    """An object pose is not a finite 7-vector [x, y, z, qw, qx, qy, qz] with a unit quaternion."""


class ParameterError(MjcplanError, ValueError):
    """A parameter is out of its documented range (a negative thickness, an unknown solver, ...)."""
