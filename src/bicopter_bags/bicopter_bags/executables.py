"""The executables of bicopter_bags: console scripts that import nothing heavy, so that Ctrl-C
is honoured while a node's own modules load (:mod:`bicopter_common.entry`)."""

from bicopter_common.entry import node_main

recorder = node_main('bicopter_bags.recorder_node', kernels='interpreted')
replay = node_main('bicopter_bags.replay_node', kernels='interpreted')
