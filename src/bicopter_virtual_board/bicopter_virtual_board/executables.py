"""The executables of bicopter_virtual_board: console scripts that import nothing heavy, so that
Ctrl-C is honoured while the board's own modules load (:mod:`bicopter_common.entry`)."""

from bicopter_common.entry import node_main

virtual_board = node_main('bicopter_virtual_board.virtual_board', kernels='eager')
