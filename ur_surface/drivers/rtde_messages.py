"""ur_rtde's own console output, caught and turned into the tool's messages.

ur_rtde 1.6.5 (C++) writes straight to the process's file descriptor 2: ``connect: Connection
refused`` before its constructors raise, ``RTDEControlInterface: RTDE control script is not
running!`` from every control call made while the script is not running. The RTDE driver never
makes such a call on purpose (it checks ``isProgramRunning`` first), but the script can stop
between the check and the call (a protective stop during moveL or the stop). So it runs the
connect and disconnect steps, arming the watchdog, the stop path and moveL's wait inside
:func:`captured_fd2`, which redirects descriptor 2 to a temporary file for the duration and
hands back what was written, so that the caller can say in one line of its own what went wrong
(:func:`connect_failure`).

Not per tick: a redirection costs a few system calls.
"""

from __future__ import annotations

import contextlib
import os
import socket
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field

#: the controller ports ur_rtde's interfaces connect to, with what they are
UR_PORTS = ((30004, "RTDE"), (29999, "dashboard"), (30003, "script"))

#: line prefixes ur_rtde writes itself (anything else captured is passed on unchanged)
_UR_RTDE_MARKS = ("RTDE", "connect:", "Dashboard", "ur_rtde", "Script", "Reconnect", "Failed")


@dataclass
class Captured:
    """What was written to descriptor 2 inside :func:`captured_fd2` (filled on exit)."""

    lines: list[str] = field(default_factory=list)  #: ur_rtde's lines
    others: list[str] = field(default_factory=list)  #: lines of anyone else (passed on)

    @property
    def last(self) -> str:
        """ur_rtde's last line ("" when it wrote none)."""
        return self.lines[-1] if self.lines else ""


@contextlib.contextmanager
def captured_fd2() -> Iterator[Captured]:
    """Redirect file descriptor 2 to a temporary file while the block runs.

    On exit, what came is sorted into ur_rtde's lines and the others, and the others are
    written to the real stderr.
    """
    out = Captured()
    with contextlib.suppress(Exception):
        sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no descriptor 2 (a daemon): nothing to capture
        yield out
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            with contextlib.suppress(Exception):
                sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace")
            for line in text.splitlines():
                if not line.strip():
                    continue
                (out.lines if line.startswith(_UR_RTDE_MARKS) else out.others).append(line)
            if out.others:
                print("\n".join(out.others), file=sys.stderr)


def probe_ports(host: str, timeout: float = 1.0) -> list[str]:
    """Try a TCP connection to each controller port of ``host``.

    Returns one phrase per port that failed, e.g. ``"RTDE port 30004: connection refused"``
    (empty: all accepted).
    """
    failed = []
    for port, what in UR_PORTS:
        try:
            with socket.create_connection((host, port), timeout=timeout):
                pass
        except TimeoutError:
            failed.append(f"{what} port {port}: no answer within {timeout:g} s")
        except OSError as exc:
            reason = (exc.strerror or str(exc)).lower()
            failed.append(f"{what} port {port}: {reason}")
    return failed


def connect_failure(host: str, exc: BaseException, captured: Captured) -> str:
    """One line: why ur_rtde could not connect to ``host`` and what was tried."""
    failed = probe_ports(host)
    tried = ", ".join(f"{what} {port}" for port, what in UR_PORTS)
    if failed:
        why = "; ".join(failed)
    else:
        detail = str(exc).strip() or captured.last or type(exc).__name__
        why = f"the ports accept connections but ur_rtde gave up: {detail}"
        state = dashboard_state(host)
        if state:
            why = f"{why}; the robot reports {state}"
    hint = ""
    if any("refused" in f for f in failed):
        hint = " (is the controller on, the address right, and RTDE enabled?)"
    elif failed:
        hint = " (is the address right and the network cable in?)"
    return f"could not connect to the robot at {host} (tried {tried}): {why}{hint}"


def dashboard_query(host: str, lines: list[str], timeout: float = 1.0) -> list[str]:
    """Ask the dashboard server (29999) one line each; the replies ([] when it does not answer).

    Read-only questions only (robotmode, safetystatus, programState, ...).
    """
    replies = []
    try:
        with socket.create_connection((host, 29999), timeout=timeout) as s:
            f = s.makefile("rw", encoding="utf-8", errors="replace")
            f.readline()  # welcome
            for line in lines:
                f.write(line + "\n")
                f.flush()
                replies.append(f.readline().strip())
    except OSError:
        return replies
    return replies


def dashboard_state(host: str) -> str:
    """The robot's state from the dashboard, in words a user can act on.

    E.g. ``"Robotmode: RUNNING, Safetystatus: PROTECTIVE_STOP, PAUSED rtde_control"``
    ("protective stop" spelled out); "" when the dashboard is silent.
    """
    replies = dashboard_query(host, ["robotmode", "safetystatus", "programState"])
    if not replies:
        return ""
    text = ", ".join(replies)
    for word, spelled in (("PROTECTIVE_STOP", "a protective stop"),
                          ("EMERGENCY_STOP", "an emergency stop"),
                          ("SAFEGUARD_STOP", "a safeguard stop")):
        if word in text:
            text += f" ({spelled}: clear it on the teach pendant, then try again)"
            break
    return text
