"""Transports only move datagrams; packet faults are seeded and counted."""

from __future__ import annotations

import pytest

from harness.core.errors import HarnessError
from harness.link.impair import FaultyTransport, PacketFaults
from harness.link.transport import MemoryTransport, UdpTransport, parse_udp_endpoint


def test_memory_pair_moves_datagrams_in_order_both_ways():
    a, b = MemoryTransport.pair()
    a.send(b"one")
    a.send(b"two")
    b.send(b"back")
    assert [b.recv(0), b.recv(0), b.recv(0)] == [b"one", b"two", None]
    assert a.recv(0) == b"back"


def test_udp_loopback_moves_datagrams_and_answers_the_last_sender():
    server = UdpTransport()
    client = UdpTransport(remote=server.local_address)
    try:
        assert server.recv(0.0) is None
        client.send(b"frame")
        assert server.recv(1.0) == b"frame"
        server.send(b"commands")  # to the last sender
        assert client.recv(1.0) == b"commands"
        assert client.recv(0.01) is None  # times out
    finally:
        server.close()
        client.close()


def test_udp_endpoints_are_parsed_with_one_line_errors():
    assert parse_udp_endpoint("udp:127.0.0.1:14550") == ("127.0.0.1", 14550)
    for bad in ("udp:127.0.0.1", "udp:127.0.0.1:x", "udp:127.0.0.1:70000"):
        with pytest.raises(HarnessError, match="bad UDP endpoint"):
            parse_udp_endpoint(bad)


def test_packet_faults_are_seeded_and_counted():
    def run(seed):
        a, b = MemoryTransport.pair()
        faulty = FaultyTransport(a, PacketFaults(loss=0.1, duplication=0.1, reorder=0.1,
                                                 seed=seed))
        for i in range(1000):
            faulty.send(i.to_bytes(2, "little"))
        faulty.recv(0)  # nothing to receive: a held datagram is released
        got = []
        while (d := b.recv(0)) is not None:
            got.append(int.from_bytes(d, "little"))
        return got, faulty.send_pipe

    got, pipe = run(1)
    assert got == run(1)[0] and got != run(2)[0]
    assert 60 < pipe.lost < 140 and pipe.duplicated > 50 and pipe.reordered > 50
    assert len(got) == 1000 - pipe.lost + pipe.duplicated
    assert got != sorted(got)
    with pytest.raises(ValueError, match="loss"):
        PacketFaults(loss=1.0)
