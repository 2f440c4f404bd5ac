"""The estimator's parameters through rclpy's parameter services (what ``ros2 param`` uses): an
integer given for a double parameter is the number it says, from the command line
(docs/estimation.md's ``-p acc_full_scale_g:=16``), a parameter file and ``set_parameters``."""

NODE = 'attitude_estimator'


def _doubles(values):
    """Whether every value the get_parameters service answered is a double (a Python float:
    an INTEGER parameter value comes back as an int)."""
    return all(isinstance(v, float) for value in values.values()
               for v in (value if not isinstance(value, (int, float)) else [value]))


def test_integers_for_doubles_from_the_command_line_a_file_and_set(ros_graph, tmp_path):
    params = tmp_path / 'estimator.yaml'
    params.write_text(f'{NODE}:\n  ros__parameters:\n    gyro_full_scale_dps: 1000\n'
                      '    mounting_rpy: [0, 0, 0]\n')
    proc = ros_graph.start('bicopter_estimation', 'attitude_estimator', '--ros-args',
                           '-p', 'acc_full_scale_g:=16', '--params-file', str(params))
    probe = ros_graph.probe
    names = ['acc_full_scale_g', 'gyro_full_scale_dps', 'mounting_rpy']
    got = probe.get_parameters(NODE, names, timeout=120.0)
    assert proc.alive(), proc.output()
    assert got['acc_full_scale_g'] == 16.0 and got['gyro_full_scale_dps'] == 1000.0
    assert list(got['mounting_rpy']) == [0.0, 0.0, 0.0] and _doubles(got), got
    # set_parameters with an INTEGER value (what `ros2 param set … acc_full_scale_g 4` sends)
    assert probe.set_parameters(NODE, {'acc_full_scale_g': 4}) == [(True, '')]
    got = probe.get_parameters(NODE, ['acc_full_scale_g'])
    assert got == {'acc_full_scale_g': 4.0} and _doubles(got), got
    # an integer out of range is refused as the double would be, with the reason
    [(ok, reason)] = probe.set_parameters(NODE, {'acc_full_scale_g': 64})
    assert not ok and reason.startswith('acc_full_scale_g = 64.0 is above its maximum'), reason
    assert probe.get_parameters(NODE, ['acc_full_scale_g']) == {'acc_full_scale_g': 4.0}
