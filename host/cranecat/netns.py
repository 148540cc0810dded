"""A private network namespace with a veth pair: a wire for the emulated segment.

Both veth ends live inside the namespace, so no EtherCAT frame ever reaches the host's
own interfaces. The emulator runs in the namespace as a separate process; the master
enters the namespace with setns(2) (`entered`) or runs under `ip netns exec`.
"""
from __future__ import annotations

from cranecat.errors import DeviceIOError
import contextlib
import ctypes
import ctypes.util
import os
import shutil
import subprocess
import uuid
from collections.abc import Iterator
from dataclasses import dataclass

CLONE_NEWNET = 0x40000000
NETNS_DIR = "/var/run/netns"


class NamespaceError(DeviceIOError, RuntimeError):
    """The namespace or veth pair could not be created (usually: not root)."""


def namespace_support() -> str | None:
    """None when namespaces can be created here, else the reason why not."""
    if os.geteuid() != 0:
        return "not root: creating a network namespace needs root (CAP_SYS_ADMIN)"
    if shutil.which("ip") is None:
        return "iproute2 ('ip') is not installed"
    return None


def _ip(*args: str) -> None:
    proc = subprocess.run(["ip", *args], capture_output=True, text=True)
    if proc.returncode != 0:
        raise NamespaceError(f"ip {' '.join(args)}: {proc.stderr.strip() or proc.returncode}")


@dataclass(frozen=True)
class VethSegment:
    """Namespace name and the two interface names inside it."""

    namespace: str
    master_iface: str
    emulator_iface: str

    def exec_prefix(self) -> list[str]:
        """argv prefix that runs a command inside the namespace."""
        return ["ip", "netns", "exec", self.namespace]


def _quiet_interface(ns: str, iface: str) -> None:
    # No IPv6 router solicitations or DAD frames: only EtherCAT on this wire.
    for key in (f"net.ipv6.conf.{iface}.disable_ipv6",):
        subprocess.run(["ip", "netns", "exec", ns, "sysctl", "-q", "-w", f"{key}=1"],
                       capture_output=True)


@contextlib.contextmanager
def veth_segment(prefix: str = "cc") -> Iterator[VethSegment]:
    """Create namespace + veth pair, yield their names, delete both afterwards."""
    reason = namespace_support()
    if reason:
        raise NamespaceError(reason)
    tag = uuid.uuid4().hex[:6]
    seg = VethSegment(f"{prefix}{tag}", f"ecm{tag}", f"ecs{tag}")
    _ip("netns", "add", seg.namespace)
    try:
        _ip("-n", seg.namespace, "link", "add", seg.master_iface, "type", "veth",
            "peer", "name", seg.emulator_iface)
        for iface in (seg.master_iface, seg.emulator_iface):
            _quiet_interface(seg.namespace, iface)
            _ip("-n", seg.namespace, "link", "set", iface, "up")
        yield seg
    finally:
        # Deleting the namespace destroys the veth pair with it.
        subprocess.run(["ip", "netns", "del", seg.namespace], capture_output=True)


def _setns(fd: int) -> None:
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    if libc.setns(fd, CLONE_NEWNET) != 0:
        err = ctypes.get_errno()
        raise NamespaceError(f"setns failed: {os.strerror(err)}")


@contextlib.contextmanager
def entered(namespace: str) -> Iterator[None]:
    """Run the calling thread inside `namespace`; sockets opened meanwhile stay there.

    Meant for a process's main thread (setns switches only the calling thread).
    """
    original = os.open("/proc/thread-self/ns/net", os.O_RDONLY)
    target = os.open(os.path.join(NETNS_DIR, namespace), os.O_RDONLY)
    try:
        _setns(target)
        try:
            yield
        finally:
            _setns(original)
    finally:
        os.close(target)
        os.close(original)
