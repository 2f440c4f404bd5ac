"""The estimator's parameters through rclpy's parameter services (what ``ros2 param`` uses): an
integer given for a double parameter is the number it says, from the command line
(docs/estimation.md's ``-p acc_full_scale_g:=16``), a parameter file and ``set_parameters``."""

from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters
from rclpy.parameter import parameter_value_to_python

NODE = 'attitude_estimator'


def _typed(probe, names, timeout=10.0):
    """``{name: (ParameterType, value)}`` as the node's get_parameters service answers."""
    resp = probe.call(GetParameters, f'{NODE}/get_parameters',
                      GetParameters.Request(names=list(names)), timeout)
    return {n: (v.type, parameter_value_to_python(v)) for n, v in zip(names, resp.values)}


def test_integers_for_doubles_from_the_command_line_a_file_and_set(ros_graph, tmp_path):
    params = tmp_path / 'estimator.yaml'
    params.write_text(f'{NODE}:\n  ros__parameters:\n    gyro_full_scale_dps: 1000\n'
                      '    mounting_rpy: [0, 0, 0]\n')
    proc = ros_graph.start('bicopter_estimation', 'attitude_estimator', '--ros-args',
                           '-p', 'acc_full_scale_g:=16', '--params-file', str(params))
    probe = ros_graph.probe
    names = ['acc_full_scale_g', 'gyro_full_scale_dps', 'mounting_rpy']
    got = _typed(probe, names, timeout=120.0)
    assert proc.alive(), proc.output()
    assert got['acc_full_scale_g'] == (ParameterType.PARAMETER_DOUBLE, 16.0)
    assert got['gyro_full_scale_dps'] == (ParameterType.PARAMETER_DOUBLE, 1000.0)
    kind, rpy = got['mounting_rpy']
    assert kind == ParameterType.PARAMETER_DOUBLE_ARRAY and list(rpy) == [0.0, 0.0, 0.0]
    # set_parameters with an INTEGER value (what `ros2 param set … acc_full_scale_g 4` sends)
    assert probe.set_parameters(NODE, {'acc_full_scale_g': 4}) == [(True, '')]
    assert _typed(probe, ['acc_full_scale_g']) == {
        'acc_full_scale_g': (ParameterType.PARAMETER_DOUBLE, 4.0)}
    # an integer out of range is refused as the double would be, with the reason
    [(ok, reason)] = probe.set_parameters(NODE, {'acc_full_scale_g': 64})
    assert not ok and reason.startswith('acc_full_scale_g = 64.0 is above its maximum'), reason
    assert _typed(probe, ['acc_full_scale_g'])['acc_full_scale_g'][1] == 4.0
