"""The executables of bicopter_estimation: console scripts that import nothing heavy, so that Ctrl-C
is honoured while a node's own modules load (:mod:`bicopter_common.entry`)."""

from bicopter_common.entry import node_main

attitude_estimator = node_main('bicopter_estimation.estimator_node', kernels='interpreted')
