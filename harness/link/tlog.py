"""MAVLink telemetry log (.tlog): each packet preceded by a big-endian uint64 timestamp (us).

This is the format pymavlink's `mavlogdump.py`, MAVProxy and Mission Planner read. Timestamps
are a fixed date (`EPOCH_USEC`, 2015-01-01T00:00:00Z, MAVLink's signing epoch) plus the SIM
time of the frame, so packets are spaced in sim time, the file carries a plausible date and
its stamps do not depend on when or how fast the run was flown (a real-time run's telemetry
repeats a batch run's, stamps and bytes). A run's
link.tlog holds the lockstep link's packets and the ground-station telemetry
(`harness.link.telemetry`: HEARTBEAT at 1 Hz, so `mavsummarize.py` reports the flight's
duration and `mavflightmodes.py` its mode).
"""

from __future__ import annotations

import struct
from pathlib import Path

from harness.core.files import os_error
from harness.link.mavlink2 import split_packets

_STAMP = struct.Struct(">Q")
EPOCH_USEC = 1_420_070_400_000_000  # 2015-01-01T00:00:00Z


class TlogWriter:
    """Appends every MAVLink packet of the datagrams given to `record` to a .tlog file; an
    OSError (a full disk) is a one-line HarnessError naming the file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")  # noqa: SIM115 - closed by close()
        except OSError as exc:
            raise os_error(self.path, exc) from None
        self._base_usec = EPOCH_USEC
        self.sim_time_usec = 0
        self.packets = 0

    def record(self, datagram: bytes, sent: bool = True) -> None:
        stamp = _STAMP.pack(self._base_usec + self.sim_time_usec)
        write = self._file.write
        try:
            for packet in split_packets(datagram):
                write(stamp)
                write(packet)
                self.packets += 1
        except OSError as exc:
            raise os_error(self.path, exc) from None

    def record_packet(self, packet: bytes, sim_time_usec: int) -> None:
        """One MAVLink packet stamped with its own sim time (us): ground-station telemetry."""
        if self._file.closed:
            return
        try:
            self._file.write(_STAMP.pack(self._base_usec + sim_time_usec))
            self._file.write(packet)
        except OSError as exc:
            raise os_error(self.path, exc) from None
        self.packets += 1

    def close(self) -> None:
        if not self._file.closed:
            try:
                self._file.close()
            except OSError as exc:
                raise os_error(self.path, exc) from None

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
