"""The executables of bicopter_ground_station: console scripts that import nothing heavy, so that
Ctrl-C is honoured while a node's own modules load (:mod:`bicopter_common.entry`)."""

from bicopter_common.entry import node_main

ground_station = node_main('bicopter_ground_station.ground_station_node', kernels='interpreted')
