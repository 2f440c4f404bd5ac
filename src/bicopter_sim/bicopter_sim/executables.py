"""The executables of bicopter_sim: console scripts that import nothing heavy, so that Ctrl-C
is honoured while a node's own modules load (:mod:`bicopter_common.entry`)."""

from bicopter_common.entry import node_main

plant = node_main('bicopter_sim.plant_node', kernels='deferred')
imu = node_main('bicopter_sim.imu_node', kernels='interpreted')
