"""The internet sockets a process holds (ROS-free, Linux): which addresses it listens on.

``/proc/<pid>/fd`` names each socket the process has open by inode; ``/proc/<pid>/net/{udp,
udp6,tcp,tcp6}`` lists every socket of its network namespace with its local address and inode.
"""

from dataclasses import dataclass
import ipaddress
import os
import socket
import sys

PROTOCOLS = ('udp', 'udp6', 'tcp', 'tcp6')


@dataclass(frozen=True)
class Socket:
    """One socket: ``protocol`` (udp, udp6, tcp, tcp6), local ``address`` and ``port``."""

    protocol: str
    address: str
    port: int

    @property
    def loopback(self):
        """Bound to a loopback address (127.0.0.0/8, ::1, or ::ffff:127.x.x.x)."""
        ip = ipaddress.ip_address(self.address)
        mapped = getattr(ip, 'ipv4_mapped', None)
        return (mapped or ip).is_loopback

    def __str__(self):
        host = f'[{self.address}]' if ':' in self.address else self.address
        return f'{self.protocol} {host}:{self.port}'


def process_sockets(pid):
    """The :class:`Socket` list of process ``pid`` (its threads' too); ``[]`` once it is gone."""
    inodes = set()
    try:
        names = os.listdir(f'/proc/{pid}/fd')
    except (FileNotFoundError, ProcessLookupError):
        return []
    for name in names:
        try:
            target = os.readlink(f'/proc/{pid}/fd/{name}')
        except OSError:  # closed since the listing
            continue
        if target.startswith('socket:['):
            inodes.add(int(target[len('socket:['):-1]))
    found = []
    for protocol in PROTOCOLS:
        try:
            with open(f'/proc/{pid}/net/{protocol}', encoding='ascii') as f:
                rows = f.read().splitlines()[1:]
        except FileNotFoundError:  # no IPv6, or the process ended
            continue
        for row in rows:
            fields = row.split()
            if int(fields[9]) in inodes:
                address, port = _address(fields[1])
                found.append(Socket(protocol, address, port))
    return found


def _address(field):
    """``0100007F:1F90`` (or 32 hex digits for IPv6) → ``('127.0.0.1', 8080)``."""
    hex_address, hex_port = field.split(':')
    raw = bytes.fromhex(hex_address)
    if sys.byteorder == 'little':  # the kernel prints each 32-bit word in host order
        raw = b''.join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    family = socket.AF_INET if len(raw) == 4 else socket.AF_INET6
    return socket.inet_ntop(family, raw), int(hex_port, 16)
