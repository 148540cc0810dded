"""The receive queue of SOEM's raw socket, emptied before every bus transaction.

SOEM matches a reply to its request by the 8-bit frame index alone and cycles through only
16 indexes (EC_MAXBUF). Replies that arrive after SOEM gave up on their request — a segment
that stalled and then answered its backlog, a retry answered twice — stay queued in the
socket and are taken, at the next wait on the same index, as the answer to a newer request:
an LRW then reads process data of another frame, and a state read interprets LRW data as an
AL status ("0x0B+ERROR", AL status codes no slave sent). The master sends one request at a
time and waits for it, so whatever is queued before a request is sent is stale by
definition; reading the queue empty first keeps it from reaching SOEM.

pysoem does not expose the socket, so `SoemSocket.attach` finds it as the one raw packet
socket that `Master.open` created, and works on a duplicate of its descriptor.
"""
from __future__ import annotations

import os
import socket
from collections.abc import Callable, Iterator
from contextlib import contextmanager

MAX_DRAIN = 4096  # frames per drain; a socket buffer holds far fewer


def _socket_fds() -> set[int]:
    fds = set()
    for name in os.listdir("/proc/self/fd"):
        try:
            if os.readlink(f"/proc/self/fd/{name}").startswith("socket:"):
                fds.add(int(name))
        except OSError:
            continue  # closed meanwhile (the listing's own descriptor)
    return fds


class SoemSocket:
    """Non-blocking duplicate of SOEM's raw socket, used only to discard queued frames."""

    def __init__(self, sock: socket.socket | None):
        self._sock = sock
        #: Frames discarded because they were queued before a request was sent.
        self.stale_frames = 0

    @classmethod
    @contextmanager
    def attach(cls) -> Iterator[Callable[[], SoemSocket]]:
        """`with SoemSocket.attach() as found: master.open(...)`; then `found()` is the socket.

        Without exactly one new AF_PACKET socket (another platform, another pysoem), the
        result drains nothing rather than guess.
        """
        before = _socket_fds()
        result: list[SoemSocket] = []

        def found() -> SoemSocket:
            return result[0]

        try:
            yield found
        finally:
            result.append(cls(cls._adopt(_socket_fds() - before)))

    @staticmethod
    def _adopt(new_fds: set[int]) -> socket.socket | None:
        candidates = []
        for fd in new_fds:
            try:
                sock = socket.socket(fileno=os.dup(fd))
            except OSError:
                continue
            if sock.family == socket.AF_PACKET:
                candidates.append(sock)
            else:
                sock.close()
        if len(candidates) != 1:
            for sock in candidates:
                sock.close()
            return None
        sock = candidates[0]
        sock.setblocking(False)
        return sock

    @property
    def attached(self) -> bool:
        return self._sock is not None

    def drain(self) -> int:
        """Discard every frame queued now; returns how many there were."""
        if self._sock is None:
            return 0
        n = 0
        try:
            while n < MAX_DRAIN:
                self._sock.recv(2048)
                n += 1
        except (BlockingIOError, InterruptedError):
            pass
        except OSError:
            pass  # interface went away: SOEM will report lost frames itself
        self.stale_frames += n
        return n

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None
