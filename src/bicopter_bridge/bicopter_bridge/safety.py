"""When the bridge may drive motors directly (bench-test mode, SET_MOTOR): one rule, ROS-free."""

from bicopter_msp.payloads import MULTIWII


def bench_refusal(enabled, connected, status, dialect, multiwii_dynbalance):
    """Why a SET_MOTOR must not be sent now, or None.

    ``status``: the board's latest :class:`~bicopter_msp.payloads.Status` (None before the first
    one). Betaflight takes SET_MOTOR only while disarmed; MultiWii only in its DYNBALANCE build,
    which has no arming at all. Never while the board reports armed, never before its state is
    known.
    """
    if not enabled:
        return 'bench_test is off'
    if not connected:
        return 'board not connected'
    if status is None:
        return 'board state unknown (no STATUS yet)'
    if status.armed():
        return 'board is armed'
    if dialect == MULTIWII and not multiwii_dynbalance:
        return 'MultiWii has SET_MOTOR only in its DYNBALANCE build (multiwii_dynbalance)'
    return None
