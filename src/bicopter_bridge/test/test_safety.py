"""The bench-test rule: when the bridge may drive motors directly (SET_MOTOR)."""

from bicopter_bridge.safety import bench_refusal
from bicopter_msp import payloads as m


def test_bench_test_refusals():
    disarmed, armed = m.Status(mode_flags=0), m.Status(mode_flags=1)
    assert bench_refusal(False, True, disarmed, m.BETAFLIGHT, False) == 'bench_test is off'
    assert 'not connected' in bench_refusal(True, False, disarmed, m.BETAFLIGHT, False)
    assert 'unknown' in bench_refusal(True, True, None, m.BETAFLIGHT, False)
    assert 'armed' in bench_refusal(True, True, armed, m.BETAFLIGHT, False)
    assert bench_refusal(True, True, disarmed, m.BETAFLIGHT, False) is None
    assert 'DYNBALANCE' in bench_refusal(True, True, disarmed, m.MULTIWII, False)
    assert bench_refusal(True, True, disarmed, m.MULTIWII, True) is None
    assert 'armed' in bench_refusal(True, True, armed, m.MULTIWII, True)
