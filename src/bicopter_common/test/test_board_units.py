"""The one GUI ↔ board gain conversion: steps, refusals with the nearest step, both dialects."""

import pytest

from bicopter_common.board_units import (BETAFLIGHT, MULTIWII, MULTIWII_ACC_1G,
                                         MULTIWII_GYRO_PER_DPS, gain_from_board, gain_to_board)


@pytest.mark.parametrize('value, term, n', [(3.3, 'kp', 33), (0.030, 'ki', 30), (23, 'kd', 23),
                                            (0.1, 'kp', 1), (0.010, 'ki', 10), (25.5, 'kp', 255),
                                            (0.0, 'ki', 0), (0.255, 'ki', 255)])
def test_multiwii_gui_values_are_their_board_steps(value, term, n):
    assert gain_to_board(value, term, MULTIWII) == (n, None)
    assert gain_from_board(n, term, MULTIWII) == pytest.approx(value)


def test_values_between_steps_or_out_of_range_are_refused_with_the_reason():
    n, reason = gain_to_board(3.33, 'kp', MULTIWII)
    assert n is None and 'not a step' in reason and 'nearest 3.3' in reason
    n, reason = gain_to_board(25.6, 'kp', MULTIWII)
    assert n is None and 'outside the board range 0..25.5' in reason
    assert gain_to_board(-0.1, 'kp', MULTIWII)[0] is None
    # the tolerance is relative: a large integer with float noise is still its step, a
    # fraction of a step is not
    assert gain_to_board(230.00000001, 'kd', MULTIWII) == (230, None)
    assert gain_to_board(230.001, 'kd', MULTIWII)[0] is None


def test_betaflight_gains_are_the_integers():
    assert gain_to_board(45, 'kp', BETAFLIGHT) == (45, None)
    assert gain_to_board(45.5, 'kp', BETAFLIGHT)[0] is None


def test_multiwii_driver_scales():
    assert MULTIWII_ACC_1G == 512 and MULTIWII_GYRO_PER_DPS == pytest.approx(4.1)
