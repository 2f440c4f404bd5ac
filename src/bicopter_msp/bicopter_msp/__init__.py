"""MSP (MultiWii Serial Protocol) for MultiWii 2.4 and Betaflight boards; no ROS, no I/O.

- :mod:`.codec`: v1 (+ jumbo) and v2 framing, checksums.
- :mod:`.parser`: the streaming parser (resync on every byte, timeouts, counted events).
- :mod:`.payloads`: typed payloads of both dialects.
- :mod:`.units`: board units and axes ↔ SI / FLU.
- :mod:`.flags`: Betaflight's arming-disable flags by firmware version.
- :mod:`.gains`, :mod:`.rc`: GUI-unit gains, RC pulses.
- :mod:`.plan`: poll plans, their byte budget, the poll scheduler.
- :mod:`.timing`: when a polled sample was taken, how long replies take.
- :mod:`.client`: the host side of a session (identify, poll, transactions, RC keep-alive).
"""

from .codec import ERROR, FROM_BOARD, TO_BOARD, V1, V2, Frame, crc8_dvb_s2, encode_v1, encode_v2
from .parser import StreamParser

__all__ = ['ERROR', 'FROM_BOARD', 'TO_BOARD', 'V1', 'V2', 'Frame', 'StreamParser', 'crc8_dvb_s2',
           'encode_v1', 'encode_v2']
