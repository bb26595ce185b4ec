"""Serial ports by name: checked before a command starts, and the adapter latency that goes
with each kind of port.

A port name is a device path (``/dev/ttyUSB0``, ``/dev/serial/by-id/...``, a pty, a symlink to
one) or a pyserial URL (``socket://host:port``, ``loop://``). :func:`check_port` refuses a
device path that does not exist or is not a character device, in one line, before anything is
opened or written. :func:`adapter_latency_ms` is the reply latency ``run``, ``calibrate`` and
``scan`` give the SDK's timeouts unless told: a USB serial adapter's latency timer (read from
sysfs), :data:`PTY_LATENCY_MS` for a pseudo-terminal, else the SDK's 16 ms.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from pathlib import Path

from animajaw.errors import DataFileError

SYSFS_ROOT = "/sys"
#: A pseudo-terminal has no latency timer; what stands in its place is the process serving it
#: (an emulator) being scheduled: 2 ms, so a reply times out 6 ms after its request (plus its
#: bytes), inside a 100 Hz tick, and a lost reply can be retried.
PTY_LATENCY_MS = 2.0


@dataclass(frozen=True)
class LatencyTimer:
    """The USB serial latency timer of a port: ``latency_ms`` from ``path`` (sysfs)."""

    device: str
    path: str
    latency_ms: int


def usb_serial_latency(port_name: str, sysfs_root=SYSFS_ROOT) -> LatencyTimer | None:
    """The latency timer of the USB serial adapter behind ``port_name`` (symlinks such as
    ``/dev/serial/by-id/...`` resolved), or None when the port has none (a pty, a socket://
    URL, a CDC-ACM device) or it cannot be read."""
    if "://" in port_name:
        return None
    device = os.path.basename(os.path.realpath(port_name))
    path = Path(sysfs_root) / "bus" / "usb-serial" / "devices" / device / "latency_timer"
    try:
        value = int(path.read_text().strip())
    except (OSError, ValueError):
        return None
    return LatencyTimer(device, str(path), value)


def latency_default_words() -> str:
    """How :func:`adapter_latency_ms` chooses, in words for a --latency-ms help text."""
    from animajaw.hw.sdk import DEFAULT_LATENCY_MS

    return (f"chosen from the port: a USB serial adapter's latency timer, {PTY_LATENCY_MS:g} ms "
            f"for a pseudo-terminal, else {DEFAULT_LATENCY_MS:g}")


def adapter_latency_ms(port: str, timer: LatencyTimer | None = None,
                       sysfs_root=SYSFS_ROOT) -> tuple[float, str]:
    """(reply latency in ms, where it comes from) for ``port``: its USB serial latency timer
    (``timer``, else read from sysfs), :data:`PTY_LATENCY_MS` for a pty, else the SDK's figure
    (an FTDI adapter's default; a guess on the short side would make live servos look absent)."""
    from animajaw.hw.sdk import DEFAULT_LATENCY_MS

    timer = timer or usb_serial_latency(port, sysfs_root)
    if timer is not None:
        return float(timer.latency_ms), f"the USB serial latency timer of {timer.device}"
    if is_pty(port):
        return PTY_LATENCY_MS, "a pseudo-terminal: no adapter, time for the process serving it"
    return float(DEFAULT_LATENCY_MS), "the SDK's figure for an adapter of unknown latency"


def is_url(port: str) -> bool:
    return "://" in port


def check_port(port: str, key: str = "--port") -> str:
    """``port`` if it is a URL or an existing character device (symlinks followed), else
    DataFileError naming it."""
    if is_url(port):
        return port
    expected = "an existing serial port: a device such as /dev/ttyUSB0, or socket://HOST:PORT"
    try:
        mode = os.stat(port).st_mode
    except OSError as exc:
        raise DataFileError(port, key, port, f"{expected} ({exc.strerror})") from None
    if not stat.S_ISCHR(mode):
        kind = "folder" if stat.S_ISDIR(mode) else "file"
        raise DataFileError(port, key, port, f"{expected} (this is a {kind})")
    return port


def is_pty(port: str) -> bool:
    """True when ``port`` (after symlinks) is a pseudo-terminal's slave device."""
    if is_url(port):
        return False
    return str(Path(os.path.realpath(port))).startswith("/dev/pts/")
