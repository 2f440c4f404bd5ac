"""The executables of bicopter_control: console scripts that import nothing heavy, so that Ctrl-C
is honoured while a node's own modules load (:mod:`bicopter_common.entry`)."""

from bicopter_common.entry import node_main

pid = node_main('bicopter_control.pid_node', kernels='interpreted')
mixer = node_main('bicopter_control.mixer_node', kernels='interpreted')
setpoint = node_main('bicopter_control.setpoint_node', kernels='interpreted')
