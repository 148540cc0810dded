"""SoemSocket: queued (stale) frames are discarded before a request; nothing else is touched."""
import socket

from cranecat.ethercat.rxqueue import SoemSocket


def test_drain_discards_everything_queued_and_counts_it():
    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    b.setblocking(False)
    q = SoemSocket(b)
    for i in range(5):
        a.send(bytes([i]) * 60)
    assert q.drain() == 5 and q.drain() == 0 and q.stale_frames == 5
    a.send(b"x")
    assert q.drain() == 1 and q.stale_frames == 6
    q.close()
    a.close()


def test_without_a_socket_nothing_is_drained():
    q = SoemSocket(None)
    assert not q.attached and q.drain() == 0


def test_attach_adopts_only_a_single_new_packet_socket():
    with SoemSocket.attach() as found:
        s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)   # not AF_PACKET: not SOEM's
    assert not found().attached
    s.close()
