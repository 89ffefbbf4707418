"""Constructing ur_rtde's two interfaces for the RTDE driver.

The ports are probed first, console output is caught, the receive threads run at the requested
priority, and ``ft_raw_wrench`` is dropped on old PolyScope.

Only imported by :mod:`ur_surface.drivers.rtde` (it loads ``ur_rtde``).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Sequence

from ur_surface.drivers.base import ConnectionLostError
from ur_surface.drivers.rtde_messages import Captured, captured_fd2, connect_failure, probe_ports


@contextlib.contextmanager
def inherited_priority(priority: int) -> Iterator[str]:
    """Run the block with this thread at SCHED_FIFO ``priority``, then restore its policy.

    Threads it creates inherit the priority. Yields what was granted; never required.
    """
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        yield "normal"
        return
    old_policy, old_param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError):
        yield "normal"
        return
    try:
        yield f"SCHED_FIFO {priority}"
    finally:
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, old_policy, old_param)


def _receive(rtde_receive, host: str, frequency: float, names: Sequence[str], upper: bool):
    """RTDEReceiveInterface on ``names``; returns (interface, has_ft_raw).

    Tried again without ``ft_raw_wrench`` if the controller does not know it (PolyScope < 5.9).
    """
    try:
        return rtde_receive.RTDEReceiveInterface(host, frequency, list(names), False, upper), True
    except RuntimeError:
        if "ft_raw_wrench" not in names:
            raise
        names = [v for v in names if v != "ft_raw_wrench"]
        return rtde_receive.RTDEReceiveInterface(host, frequency, names, False, upper), False


def connect(host: str, frequency: float, names: Sequence[str], upper_range: bool,
            thread_priority: int):
    """(control, receive, granted priority, has_ft_raw) connected to ``host``.

    The three controller ports are probed first: an address that does not answer fails in
    about a second instead of ur_rtde's own wait. ur_rtde's console lines are caught; a failure
    is one :class:`ConnectionLostError` line naming the address and the ports tried, and what
    was constructed is destroyed again.
    """
    import rtde_control  # only here: ur_rtde loads when the RTDE driver is used
    import rtde_receive

    failed = probe_ports(host)
    if failed:
        raise ConnectionLostError(connect_failure(host, ConnectionError(failed[0]), Captured()))
    flags = rtde_control.RTDEControlInterface.Flags
    flag_bits = int(flags.FLAG_UPLOAD_SCRIPT)
    if upper_range:
        flag_bits |= int(flags.FLAG_UPPER_RANGE_REGISTERS)
    control = None
    with captured_fd2() as captured:
        try:
            with inherited_priority(thread_priority) as granted:
                control = rtde_control.RTDEControlInterface(host, frequency, flag_bits)
                receive, has_ft_raw = _receive(rtde_receive, host, frequency, names, upper_range)
            return control, receive, granted, has_ft_raw
        except RuntimeError as exc:
            error = exc
    why = connect_failure(host, error, captured)
    with captured_fd2():
        del control  # its destructor disconnects
    raise ConnectionLostError(why) from error
