"""The executables of bicopter_bridge: console scripts that import nothing heavy, so that Ctrl-C
is honoured while a node's own modules load (:mod:`bicopter_common.entry`)."""

from bicopter_common.entry import node_main

serial_bridge = node_main('bicopter_bridge.bridge_node', kernels='interpreted')
