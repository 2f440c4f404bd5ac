"""Issue 15: a gain accepted by ``pid_roll`` is accepted by ``serial_bridge`` and the other way
round (they used two conversions with different tolerances), and the MultiWii constants the
control, estimation and bridge packages use are the ones of ``bicopter_common.board_units``."""

import pytest

from bicopter_common import board_units
from bicopter_control import mixer, pid, supervisor
from bicopter_estimation import multiwii
from bicopter_msp import gains, rc, units

VALUES = [3.3, 3.33, 0.03, 0.0305, 23, 23.0000001, 23.0001, 25.5, 25.6, 0.255, 230.00000001,
          230.000001, 230.00001, 25.50001, 1e-7, 99.99999999]


@pytest.mark.parametrize('value', VALUES)
@pytest.mark.parametrize('term', board_units.TERMS)
def test_pid_node_and_bridge_accept_the_same_gains(value, term):
    bridge_n, _ = gains.to_board(value, term, board_units.MULTIWII)
    gui = {'kp': 0.0, 'ki': 0.0, 'kd': 0.0, term: value}
    try:
        pid_n = pid.gui_to_u8(gui['kp'], gui['ki'], gui['kd'])[board_units.TERMS.index(term)]
    except ValueError:
        pid_n = None
    assert pid_n == bridge_n


def test_one_definition_of_the_board_constants():
    assert multiwii.ACC_1G == board_units.MULTIWII_ACC_1G
    assert units.MULTIWII_ACC_PER_G == board_units.MULTIWII_ACC_1G
    assert units.imu_scale(board_units.MULTIWII).gyro_per_dps == board_units.MULTIWII_GYRO_PER_DPS
    assert rc.MINCHECK == board_units.MINCHECK
    assert mixer.MixerConfig().min_check == board_units.MINCHECK
    assert mixer.MixerConfig().min_throttle == board_units.MINTHROTTLE
    # arming asks for the same low throttle on the graph (mixer) and on the board (bridge)
    assert supervisor.ArmingConfig().max_arm_throttle == board_units.MINCHECK
