"""The error types users catch, and the checks of plain arguments that raise them."""

import math
import signal

import pytest

from mjcplan import errors
from mjcplan.errors import Interrupted, MjcplanError, ParameterError, check_int, check_number


def test_every_user_error_is_an_mjcplan_error_and_the_value_ones_are_value_errors():
    for cls in (errors.SceneError, errors.PoseError, errors.ParameterError):
        assert issubclass(cls, MjcplanError) and issubclass(cls, ValueError)
    assert issubclass(errors.OutputError, OSError) and issubclass(errors.OutputError, MjcplanError)
    assert issubclass(errors.PlanFileError, MjcplanError) and issubclass(errors.OutputBusy, MjcplanError)
    assert issubclass(Interrupted, KeyboardInterrupt)  # the same cleanup as Ctrl-C


def test_interrupted_names_its_signal():
    interrupt = Interrupted(signal.SIGTERM)
    assert interrupt.signum == signal.SIGTERM and str(interrupt) == "SIGTERM"


@pytest.mark.parametrize("value, kwargs", [
    (True, {}), ("1", {}), (None, {}), (math.nan, {}), (math.inf, {}), (-0.1, {"minimum": 0}),
    (0, {"minimum": 0, "inclusive": False}),
])
def test_check_number_refuses(value, kwargs):
    with pytest.raises(ParameterError, match="^max_time must be") as err:
        check_number(value, "max_time", **kwargs)
    assert repr(value) in str(err.value)


def test_check_number_accepts_and_returns_a_float():
    assert check_number(0, "x", minimum=0) == 0.0 and type(check_number(3, "x")) is float
    assert check_number(1e-9, "x", minimum=0, inclusive=False) == 1e-9
    with pytest.raises(ParameterError, match="must be seconds, got -1"):
        check_number(-1, "x", minimum=0, what="seconds")


@pytest.mark.parametrize("value", [True, 1.0, 1.5, "3", None, -1])
def test_check_int_refuses(value):
    with pytest.raises(ParameterError, match="^iterations must be an integer"):
        check_int(value, "iterations", minimum=0)


def test_check_int_accepts_numpy_integers():
    import numpy as np

    assert check_int(np.int64(5), "n", minimum=1) == 5 and type(check_int(np.int64(5), "n")) is int


def test_check_array_takes_real_finite_numbers_of_the_shape_and_nothing_else():
    import numpy as np

    from mjcplan.errors import check_array, check_vector

    fast = np.array([0.1, 0.2, 0.3])
    assert check_vector(fast, "p") is fast  # the library's own arrays pass through
    np.testing.assert_array_equal(check_vector([1, 2, 3], "p"), [1.0, 2.0, 3.0])
    assert check_array([[0, 0, 1]] * 4, "n", (None, 3)).shape == (4, 3)
    assert check_vector(np.full(3, 1e308), "p")[0] == 1e308  # a sum that overflows is not a NaN
    for bad, message in (([1, 2], "shape"), ([0, 1j, 0], "real numbers"), ([True, False, True], "real numbers"),
                         (["1", "2", "3"], "real numbers"), ([0, None, 0], "real numbers"), (None, "real numbers"),
                         ([0, np.nan, 0], "NaN or infinity"), (np.array([0, -np.inf, 0]), "NaN or infinity"),
                         (np.zeros(100), "shape"), ([[1, 2], [3]], "real numbers")):
        with pytest.raises(ParameterError, match=message):
            check_vector(bad, "p")
