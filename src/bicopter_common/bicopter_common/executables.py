"""The executables of bicopter_common: console scripts that import nothing heavy, so that Ctrl-C
is honoured while a node's own modules load (:mod:`bicopter_common.entry`)."""

from .entry import node_main

container = node_main('bicopter_common.container', kernels='deferred')
