"""Process ``virtual_board``: a MultiWii 2.4 BI flight board, simulated, speaking MSP.

Runs :class:`~.board_firmware.MultiWiiFirmware` (MultiWii's estimator, angle-mode
PID and BI mixer on the simulated MPU6050 and plant) at 357 Hz in real time, and answers MSP on a
pseudo-terminal (``--pty PATH``: a symlink to the new ``/dev/pts/N``, opened by the bridge like a
USB adapter) or a TCP port on 127.0.0.1 (``--tcp PORT``, the bridge's
``socket://127.0.0.1:PORT``). Replies leave at the configured baud (``--baud``, 0 = unpaced), one
MSP frame handled per loop, as the firmware does; ``--dialect betaflight`` answers as Betaflight
4.5 does instead (one command per 10 ms serial task, its units and axes, arming-disable flags:
:class:`~.board_msp.BetaflightResponder`). No ROS: it stands where the hardware
stands. It prints a line when the host's RC starts or stops asking to arm, when the board arms
or disarms, when its gyro calibration ends, and after the first 10 RC frames.

    virtual_board --pty /tmp/bicopter_board
    virtual_board --tcp 5762 --mode flight --seed 3
    virtual_board --tcp 5761 --dialect betaflight --arm-aux 1

Started by the launcher like a node (``--ros-args -r __node:=NAME --params-file F -p k:=v``),
it takes its options from the ``-p`` values and from ``ros__parameters`` of its name in the
parameter files (keys as the long options with underscores: ``pty``, ``tcp``, ``baud``,
``mode``, ``wind_knots``, ``seed``, …); it does not join the ROS graph.
"""

import argparse
import errno
import os
import signal
import socket
import sys
import time
import tty

from bicopter_bridge.realtime import make_realtime

from .board_firmware import LOOP_TIME_US, MultiWiiFirmware
from .board_msp import responder

#: MultiWii stops reading MSP while its TX buffer (128 bytes) has less than 50 free.
TX_BUSY = 128 - 50
#: Most bytes taken from the port per loop. A UART brings 32 bytes per 2.8 ms loop at 115200
#: baud; a TCP peer can queue megabytes (a flood held in the kernel's buffers, or a dropped
#: connection's unread bytes before its end), which this drains within a fraction of a second.
READ_MAX = 65536


class PtyPort:
    """The board end of a pseudo-terminal, announced through a symlink."""

    connections = 0  # one byte stream for the pty's life (TcpPort counts its clients)

    def __init__(self, link):
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        tty.setraw(self.master)
        os.set_blocking(self.master, False)
        self.name = os.ttyname(self._slave)
        self.link = link
        if link:
            try:
                os.unlink(link)
            except FileNotFoundError:
                pass
            os.symlink(self.name, link)

    def describe(self):
        return f'{self.link} -> {self.name}' if self.link else self.name

    def read(self):
        try:
            return os.read(self.master, READ_MAX)
        except BlockingIOError:
            return b''
        except OSError as exc:
            if exc.errno == errno.EIO:
                return b''
            raise

    def write(self, data):
        try:
            return os.write(self.master, data)
        except (BlockingIOError, OSError):
            return 0

    def close(self):
        if self.link:
            try:
                if os.readlink(self.link) == self.name:
                    os.unlink(self.link)
            except OSError:
                pass
        os.close(self.master)
        os.close(self._slave)


class TcpPort:
    """One client at a time on 127.0.0.1:port; :attr:`connections` counts the clients
    accepted (each is a new byte stream: what a previous one left half-sent means nothing)."""

    def __init__(self, port):
        self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.server.bind(('127.0.0.1', port))
        self.server.listen(1)
        self.server.setblocking(False)
        self.port = self.server.getsockname()[1]
        self.client = None
        self.connections = 0

    def describe(self):
        return f'socket://127.0.0.1:{self.port}'

    def _accept(self):
        try:
            self.client, _ = self.server.accept()
            self.client.setblocking(False)
            self.client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.connections += 1
        except BlockingIOError:
            pass

    def read(self):
        """What the client sent, up to :data:`READ_MAX` bytes; at its end the client is closed
        (the next call accepts the next one)."""
        if self.client is None:
            self._accept()
            return b''
        data = bytearray()
        while len(data) < READ_MAX:
            try:
                chunk = self.client.recv(READ_MAX - len(data))
            except BlockingIOError:
                return bytes(data)
            except OSError:
                chunk = b''
            if not chunk:
                self.client.close()
                self.client = None
                break
            data += chunk
        return bytes(data)

    def write(self, data):
        if self.client is None:
            return len(data)  # nobody listening: the UART sends into the void
        try:
            return self.client.send(data)
        except BlockingIOError:
            return 0
        except OSError:
            return len(data)

    def close(self):
        if self.client is not None:
            self.client.close()
        self.server.close()


class BoardProcess:
    """The real-time loop: firmware step, MSP in, one frame answered, bytes out at the baud."""

    def __init__(self, port, firmware, baud=115200, loop_hz=1e6 / LOOP_TIME_US,
                 dialect='multiwii', acc_1g=2048, echo=False, servos=True):
        self.port = port
        self.fw = firmware
        self.msp = responder(firmware, dialect, acc_1g, servos)
        self.echo = echo
        self.baud = baud
        self.period = 1.0 / loop_hz
        self.tx = bytearray()
        self._allow = 0.0
        self.overruns = 0
        self.wall_s = 0.0  # how long run() ran (s), against fw.loops of firmware time
        self.running = True
        self._connections = port.connections

    def run(self, duration=None):
        period = self.period
        t0 = time.perf_counter()
        nxt = t0
        last = t0
        while self.running:
            now = time.perf_counter()
            if duration is not None and now - t0 > duration:
                break
            if now < nxt:
                time.sleep(nxt - now)
                now = time.perf_counter()
            self.fw.step()
            data = self.port.read()
            if self.port.connections != self._connections:
                # a new TCP client: the previous one's half-received request and unsent
                # replies are not part of its stream
                self._connections = self.port.connections
                self.msp.reset_input()
                self.tx.clear()
            if data:
                self.msp.receive(data, now)
            if len(self.tx) <= TX_BUSY:
                self.tx += self.msp.service()
            for event in self.msp.take_events():
                if self.echo:
                    print(f'virtual_board: {event}', flush=True)
            self._write(now - last)
            last = now
            nxt += period
            if now - nxt > 0.1:
                self.overruns += 1
                nxt = now
        self.wall_s = time.perf_counter() - t0

    def _write(self, dt):
        """Send queued bytes at the baud on average, a whole reply at a time.

        A UART drains a reply from the firmware's TX buffer by interrupt, so its bytes arrive
        back to back; writing whole frames keeps that true even when this process is late.
        """
        if not self.tx:
            self._allow = 0.0
            return
        if self.baud <= 0:
            n = self.port.write(bytes(self.tx))
            del self.tx[:n]
            return
        self._allow = min(self._allow + dt * self.baud / 10.0, self.baud / 10.0 * self.period)
        while self.tx and self._allow > 0:
            k = self._frame_length()
            n = self.port.write(bytes(self.tx[:k]))
            if n <= 0:
                return
            self._allow -= n
            del self.tx[:n]

    def _frame_length(self):
        """Bytes of the first queued frame (the whole queue if it does not start with one)."""
        tx = self.tx
        if len(tx) >= 5 and tx[:2] == b'$M':
            return min(len(tx), 6 + tx[3])
        return len(tx)


#: The numeric options' ranges and why they are what they are: option → (type, low, high, why).
BOUNDS = {
    'tcp': (int, 0, 65535, '0 = any free port, else a TCP port'),
    'baud': (int, 0, 4_000_000, '0 = unpaced; else a UART rate of up to 4 Mbaud'),
    'loop_hz': (float, 50.0, 1000.0, 'each cycle is one 2.8 ms step of the simulated board, so '
                '50–1000 Hz runs it at 0.14–2.8 times real time'),
    'wind_knots': (float, 0.0, 60.0, 'up to 60 kn (31 m/s, a storm no 0.7 kg bicopter flies '
                   'in), as the plant\'s wind_speed_knots'),
    'seed': (int, 0, 2**63 - 1, 'any non-negative integer (numpy\'s seeds are non-negative)'),
    'rc_rate': (int, 0, 250, 'rcRate8 in hundredths, as MultiWii\'s configurator sets it (RC '
                'RATE 0–2.50); 100 = 1 µs of stick per unit of rcCommand'),
    'rc_expo': (int, 0, 100, 'rcExpo8 in hundredths: 0 = linear to 100 = full expo (the '
                'configurator\'s range; above 109 the curve\'s second point turns negative)'),
    'thr_mid': (int, 1, 100, 'thrMid8 in hundredths of the throttle range (the configurator\'s '
                'T MID; 0 divides by zero in the firmware\'s throttle curve)'),
    'thr_expo': (int, 0, 100, 'thrExpo8 in hundredths (the configurator\'s T EXPO; above 100 the '
                 'curve falls and its points wrap in uint16)'),
    'roll_pitch_rate': (int, 0, 100, 'rollPitchRate in hundredths (the configurator\'s 0–1.00)'),
    'yaw_rate': (int, 0, 100, 'yawRate in hundredths (the configurator\'s 0–1.00)'),
    'dyn_thr_pid': (int, 0, 100, 'dynThrPID (TPA) in hundredths (the configurator\'s 0–1.00; '
                    'above 128 the firmware\'s uint8 prop2 wraps)'),
    'duration': (float, 0.01, 1e9, 'a run of at least 10 ms'),
    'rt_priority': (int, 0, 49, '0 = normal scheduling; 1–49, below the kernel\'s interrupt '
                    'threads (50)'),
}


def _bounded(option):
    """The argparse ``type`` of a numeric option: its number within :data:`BOUNDS`, refused in
    one line with the reason otherwise."""
    kind, low, high, why = BOUNDS[option]

    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f'{text!r} is not {"an integer" if kind is int else "a number"}') from None
        if not low <= value <= high:  # NaN included
            raise argparse.ArgumentTypeError(f'{text} is outside {low:g}…{high:g} ({why})')
        return value
    return parse


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        """A bad option in one line (``-h`` shows the usage)."""
        self.exit(2, f'{self.prog}: error: {message}\n')


def _parser():
    p = _Parser(prog='virtual_board', description=__doc__.split('\n\n')[0])
    where = p.add_mutually_exclusive_group()
    where.add_argument('--pty', metavar='PATH', default=None,
                       help='create a pseudo-terminal and a symlink PATH to it (default '
                            '/tmp/bicopter_board unless --tcp)')
    where.add_argument('--tcp', metavar='PORT', type=_bounded('tcp'), default=None,
                       help='listen on 127.0.0.1:PORT instead (0 = any free port)')
    p.add_argument('--baud', type=_bounded('baud'), default=115200,
                   help='pace replies at this baud (0 = off)')
    p.add_argument('--loop-hz', type=_bounded('loop_hz'), default=1e6 / LOOP_TIME_US,
                   help='firmware loop rate (default 357.14 = LOOP_TIME 2800 µs)')
    p.add_argument('--mode', choices=('testbed', 'flight'), default='testbed',
                   help='plant on the paper\'s test-bed rig or in free flight')
    p.add_argument('--profile', default='default', help='vehicle profile of bicopter_sim')
    p.add_argument('--wind-knots', type=_bounded('wind_knots'), default=0.0,
                   help='mean wind speed (knots)')
    p.add_argument('--seed', type=_bounded('seed'), default=0,
                   help='seed of the plant and sensor noise')
    p.add_argument('--dialect', choices=('multiwii', 'betaflight'), default='multiwii',
                   help='answer MSP as MultiWii 2.4 (default) or as Betaflight 4.5 (one command '
                        'per 10 ms task, its units, axes and arming-disable flags; same firmware '
                        'loop underneath; arm it with --arm-aux 1)')
    p.add_argument('--acc-1g', type=int, default=2048, choices=(256, 512, 2048, 4096),
                   help='Betaflight dialect: accelerometer counts per g in RAW_IMU (2048 as an '
                        'MPU6000; 256 as the simulator\'s virtual sensor; 4096 as a BMI160)')
    p.add_argument('--dynbalance', action='store_true',
                   help='a DYNBALANCE build: SET_MOTOR drives the motors, no flight mixer')
    p.add_argument('--arm-aux', type=int, default=0, choices=range(5),
                   help='AUX channel (1-4) configured for BOXARM; 0 = stick arming')
    p.add_argument('--rc-rate', type=_bounded('rc_rate'), default=100,
                   help='rcRate8 (MultiWii default 90)')
    p.add_argument('--rc-expo', type=_bounded('rc_expo'), default=0,
                   help='rcExpo8 (MultiWii default 65)')
    p.add_argument('--thr-mid', type=_bounded('thr_mid'), default=50, help='thrMid8 (50)')
    p.add_argument('--thr-expo', type=_bounded('thr_expo'), default=0, help='thrExpo8 (0)')
    p.add_argument('--roll-pitch-rate', type=_bounded('roll_pitch_rate'), default=0,
                   help='rollPitchRate: roll/pitch gyro P and D scaled down with the stick (0)')
    p.add_argument('--yaw-rate', type=_bounded('yaw_rate'), default=0,
                   help='yawRate: the yaw stick rate (0)')
    p.add_argument('--dyn-thr-pid', type=_bounded('dyn_thr_pid'), default=0,
                   help='dynThrPID: throttle PID attenuation above 1500 µs (0)')
    p.add_argument('--flight-mode', choices=('angle', 'horizon', 'acro'), default='angle',
                   help='the mode box active whatever the AUX channels read (angle); MSP_SET_BOX '
                        'changes the boxes')
    p.add_argument('--no-servos', action='store_true',
                   help='Betaflight dialect: a build without servos (SERVO answers $M!), as a '
                        'stock simulator build or a quad')
    p.add_argument('--eeprom', metavar='FILE', default=None,
                   help='keep the PID table across restarts in FILE (EEPROM_WRITE)')
    p.add_argument('--duration', type=_bounded('duration'), default=None,
                   help='stop after this many seconds')
    p.add_argument('--rt-priority', type=_bounded('rt_priority'), default=0, metavar='N',
                   help='run the loop at SCHED_FIFO priority N (1-49) where the OS permits, as a '
                        'board on its own MCU is never starved by the host (0 = normal)')
    return p


def _ros_args_to_options(ros_args):
    """``--ros-args`` items → long options; node name from ``-r __node:=``."""
    from bicopter_common.config import node_parameters
    name = 'virtual_board'
    values = {}
    files = []
    i = 0
    while i < len(ros_args):
        a = ros_args[i]
        nxt = ros_args[i + 1] if i + 1 < len(ros_args) else ''
        if a in ('-r', '--remap') and nxt.startswith('__node:='):
            name = nxt.split(':=', 1)[1]
        elif a == '--params-file':
            files.append(nxt)
        elif a in ('-p', '--param') and ':=' in nxt:
            k, v = nxt.split(':=', 1)
            values[k] = v
        i += 2 if a in ('-r', '--remap', '--params-file', '-p', '--param') else 1
    merged = {}
    for f in files:
        merged.update(node_parameters(f, name))
    merged.update(values)
    if str(merged.pop('use_sim_time', False)).lower() == 'true':
        raise ValueError('the virtual board stands for hardware and runs on the wall clock only; '
                         'use the realtime clock')
    out = []
    for k, v in merged.items():
        if isinstance(v, bool) or str(v).lower() in ('true', 'false'):
            if str(v).lower() == 'true':
                out.append('--' + k.replace('_', '-'))
        else:
            out += ['--' + k.replace('_', '-'), str(v)]
    return out


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        rest = argv[i + 1:]
        if '--' in rest:
            rest = rest[:rest.index('--')]
        try:
            argv = argv[:i] + _ros_args_to_options(rest)
        except ValueError as exc:
            print(f'virtual_board: error: {exc}', file=sys.stderr)
            return 2
    args = _parser().parse_args(argv)
    board = {}

    def stop(signum, frame):
        # a second SIGINT (ros2 launch sends its own after the terminal's) is ignored, through
        # the interpreter's exit too; a SIGTERM while stopping ends the process at once
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        board['stopped'] = True
        if 'proc' in board:
            board['proc'].running = False

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    try:
        sim = SimulatedBicopter(profile=args.profile, mode=args.mode,
                                wind_knots=args.wind_knots, seed=args.seed,
                                imu_period=LOOP_TIME_US * 1e-6)
        fw = MultiWiiFirmware(sim, dynbalance=args.dynbalance, arm_aux=args.arm_aux,
                              rc_rate8=args.rc_rate, rc_expo8=args.rc_expo, eeprom=args.eeprom,
                              thr_mid8=args.thr_mid, thr_expo8=args.thr_expo,
                              roll_pitch_rate=args.roll_pitch_rate, yaw_rate=args.yaw_rate,
                              dyn_thr_pid=args.dyn_thr_pid, flight_mode=args.flight_mode)
        port = (TcpPort(args.tcp) if args.tcp is not None
                else PtyPort(args.pty or '/tmp/bicopter_board'))
    except (OSError, ValueError, KeyError) as exc:
        print(f'virtual_board: error: {exc}', file=sys.stderr)
        return 2
    proc = BoardProcess(port, fw, baud=args.baud, loop_hz=args.loop_hz, dialect=args.dialect,
                        acc_1g=args.acc_1g, echo=True, servos=not args.no_servos)
    board['proc'] = proc
    if board.get('stopped'):  # interrupted while starting
        port.close()
        return 0
    name = 'MultiWii 2.4 BI' + (', Betaflight dialect' if args.dialect == 'betaflight' else '')
    print(f'virtual_board: {name} ({args.mode}) on {port.describe()} at '
          f'{args.baud} baud, loop {args.loop_hz:.1f} Hz', flush=True)
    if args.rt_priority:
        print(f'virtual_board: loop thread: {make_realtime(args.rt_priority)[1]}', flush=True)
    try:
        proc.run(args.duration)
    finally:
        port.close()
    n = proc.msp.n
    extra = (f', RX losses {n["rx_losses"]}, largest RC gap {n["rc_gap_max_ms"]:.0f} ms'
             if 'rx_losses' in n else '')
    print(f'virtual_board: stopped after {fw.loops} loops ({fw.loops * LOOP_TIME_US * 1e-6:.1f} s '
          f'of firmware time in {proc.wall_s:.1f} s), {n["handled"]} MSP frames, '
          f'{n["rc_frames"]} RC frames, {proc.overruns} overruns{extra}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
