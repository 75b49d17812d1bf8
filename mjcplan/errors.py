"""Exception types of mjcplan, and the checks of plain arguments that raise them.

Every error a user can cause (a bad scene file, a malformed pose, an out-of-range parameter) raises a
subclass of :class:`MjcplanError` whose message is one line: what is wrong, and what to do about it.
The CLI prints that line and exits non-zero; it never shows a traceback for these.
"""

from __future__ import annotations

import math
import numbers
import signal


class MjcplanError(Exception):
    """Base class of every user-facing mjcplan error."""


class SceneError(MjcplanError, ValueError):
    """A scene file is missing, malformed, or breaks the scene contract (docs/design.md §2)."""


class PoseError(MjcplanError, ValueError):
    """An object pose is not a finite 7-vector [x, y, z, qw, qx, qy, qz] with a unit quaternion."""


class ParameterError(MjcplanError, ValueError):
    """A parameter is out of its documented range (a negative thickness, an unknown solver, ...)."""


class PlanFileError(MjcplanError):
    """A plan file that is missing, not a plan file, malformed, or made for another scene."""


class OutputError(MjcplanError, OSError):
    """An output cannot be written (a directory in its place, no space left, no permission)."""


class OutputBusy(MjcplanError):
    """Another process holds the lock of an output this run would write (:class:`mjcplan.atomic.OutputLock`)."""


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is, as Ctrl-C raises KeyboardInterrupt
    (:func:`mjcplan.atomic.signals_as_interrupt`)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def short(value, limit: int = 60) -> str:
    """``repr(value)`` on one line, at most ``limit`` characters: for a message about a bad argument."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_number(value, name: str, minimum: float | None = None, inclusive: bool = True, what: str = "") -> float:
    """``value`` as a finite float (at least ``minimum``, or above it when not ``inclusive``), else a
    :class:`ParameterError` naming ``name``."""
    described = what or ("a finite number" + (f" {'>=' if inclusive else '>'} {minimum:g}" if minimum is not None else ""))
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} must be {described}, got {short(value)}")
    number = float(value)
    if not math.isfinite(number) or (minimum is not None and (number < minimum if inclusive else number <= minimum)):
        raise ParameterError(f"{name} must be {described}, got {short(value)}")
    return number


def check_int(value, name: str, minimum: int | None = None) -> int:
    """``value`` as an int (not a bool, not a float with a fraction), at least ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParameterError(f"{name} must be an integer{f' >= {minimum}' if minimum is not None else ''}, got {short(value)}")
    if minimum is not None and value < minimum:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {short(value)}")
    return int(value)


def check_array(value, name: str, shape: tuple):
    """``value`` as a float array of ``shape`` (``None`` for any length along an axis), every number real and
    finite, else a :class:`ParameterError` naming ``name``. Complex numbers (their imaginary part would be
    dropped), booleans and text are refused, not converted."""
    import numpy as np

    if type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == len(shape) and value.size <= 64:
        # the common case (the library's own arrays), in plain floats: a µs, not numpy's per-call overhead
        if all(n is None or n == m for n, m in zip(shape, value.shape)) and math.isfinite(sum(value.ravel().tolist())):
            return value
    described = "x".join("n" if n is None else str(n) for n in shape) or "a scalar"
    try:
        raw = np.asarray(value)
        if raw.dtype.kind in "cbUSV" or (raw.dtype.kind == "O" and not all(
                isinstance(v, numbers.Real) and not isinstance(v, bool) for v in raw.flat)):
            raise TypeError(raw.dtype)
        array = raw.astype(float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be {described} real numbers, got {type(value).__name__} {str(value)[:60]}") from None
    if array.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, array.shape)):
        raise ParameterError(f"{name} must be {described} numbers, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ParameterError(f"{name} contains NaN or infinity: {str(array.tolist())[:80]}")
    return array


def check_vector(value, name: str, length: int = 3):
    """``value`` as a finite real float vector of ``length`` numbers (:func:`check_array`)."""
    return check_array(value, name, (length,))
