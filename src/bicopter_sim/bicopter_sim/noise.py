"""Streams of standard normals from a ``numpy.random.Generator``, handed to compiled kernels.

The kernels take an array of normals and a read index instead of a generator, so the numpy
streams (and the results for a seed) do not depend on whether the code is compiled. Values come
in blocks of ``block`` draws: one stream is the same sequence however it is consumed, as long as
each take is a whole number of the sizes the models use (3 for the wind, 6 for the MPU6050).
"""

import numpy as np


class NormalStream:
    """Standard normals drawn from ``rng`` ``block`` at a time.

    ``reserve(n)`` returns ``(buffer, index)`` with at least ``n`` unread values at
    ``buffer[index:]``; a kernel reads from there and returns its new index, which goes back
    through ``advance(index)``.
    """

    def __init__(self, rng, block):
        self.rng = rng
        self._block = int(block)
        self.buffer = np.empty(0)
        self.index = 0

    def reserve(self, n):
        left = len(self.buffer) - self.index
        if left < n:
            fresh = self.rng.standard_normal(max(self._block, n - left))
            self.buffer = np.concatenate((self.buffer[self.index:], fresh)) if left else fresh
            self.index = 0
        return self.buffer, self.index

    def advance(self, index):
        self.index = int(index)

    def unread(self):
        """The values drawn but not yet read (a copy), for handing the stream over."""
        return self.buffer[self.index:].copy()

    def take(self, n):
        """``n`` values as a list (for Python callers)."""
        buf, i = self.reserve(n)
        self.index = i + n
        return buf[i:i + n].tolist()
