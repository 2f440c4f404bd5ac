"""Betaflight's arming-disable flags: bit → name, by firmware version. ROS-free.

Betaflight reports why it refuses to arm as a 32-bit mask in STATUS / STATUS_EX, preceded by the
number of flags its build knows (``ARMING_DISABLE_FLAGS_COUNT``). Bit i is the i-th entry of
``armingDisableFlagNames[]`` in ``src/main/fc/runtime_config.c`` (the names the CLI's ``status``
and the OSD print); the enum is ordered by criticality and ``ARM_SWITCH`` is always the last bit
(set when the arm switch is on while another flag is set, or on at boot: the switch must be
cycled low before the board arms). Tables per version (docs/bridge.md cites the sources):

- 4.4 (API 1.45): 26 flags; bit 3 ``BADRX``, bit 20 ``RPMFILTER``.
- 4.5 (API 1.46): 26 flags; bit 3 ``NOT_DISARMED``, bit 20 ``DSHOT_TELEM``.
- 2025.12 (API 1.47): 29 flags; bits 25–27 ``FLIP_SWITCH``, ``ALT_HOLD_SW``, ``POS_HOLD_SW``,
  then ``ARM_SWITCH``.

Bits 0–24 have kept their meaning from 4.5 on; for a count no table knows, bits 0–24 are named
from 4.5, the last bit ``ARMSWITCH`` and the others ``FLAG<bit>``.
"""

_COMMON = ('NOGYRO', 'FAILSAFE', 'RXLOSS', 'NOT_DISARMED', 'BOXFAILSAFE', 'RUNAWAY', 'CRASH',
           'THROTTLE', 'ANGLE', 'BOOTGRACE', 'NOPREARM', 'LOAD', 'CALIB', 'CLI', 'CMS', 'BST',
           'MSP', 'PARALYZE', 'GPS', 'RESCUE_SW', 'DSHOT_TELEM', 'REBOOT_REQD', 'DSHOT_BBANG',
           'NO_ACC_CAL', 'MOTOR_PROTO')

NAMES_4_5 = _COMMON + ('ARMSWITCH',)
NAMES_4_4 = NAMES_4_5[:3] + ('BADRX',) + NAMES_4_5[4:20] + ('RPMFILTER',) + NAMES_4_5[21:]
NAMES_2025_12 = _COMMON + ('FLIP_SWITCH', 'ALT_HOLD_SW', 'POS_HOLD_SW', 'ARM_SWITCH')

#: Bit numbers of the flags the virtual board's Betaflight personality models (4.5).
RXLOSS = 2
THROTTLE = 7
ANGLE = 8
CALIB = 12
ARMSWITCH = 25
COUNT_4_5 = len(NAMES_4_5)


def table(count, api=None):
    """The names of ``count`` flags (bit order) for API ``(major, minor)`` ``api``."""
    if count == len(NAMES_4_5):
        return NAMES_4_4 if api is not None and tuple(api) < (1, 46) else NAMES_4_5
    if count == len(NAMES_2025_12):
        return NAMES_2025_12
    return tuple(_COMMON[i] if i < len(_COMMON) else
                 ('ARMSWITCH' if i == count - 1 else f'FLAG{i}') for i in range(count))


def names(mask, count, api=None):
    """The names of the set bits of ``mask``, lowest (most critical) first."""
    t = table(count, api)
    return [t[i] if i < len(t) else f'FLAG{i}' for i in range(32) if mask >> i & 1]
