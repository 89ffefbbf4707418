"""``check --press-test`` end to end against the fake: the "user" pushes the tool through the
fake's dashboard hook (an injected push of 20 N towards the flange, at the tool tip) when
``check`` asks for it; the sign and the frame of the reading are judged as on a robot."""

from __future__ import annotations

import re
import selectors
import socket
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PROMPT = "now push the tool tip"
#: a hand pushing the tool tip towards the flange (along the flange's -z) with 20 N; long
#: enough to cover the 4 s window however late the check connects on a loaded machine
PUSH = "fake fault push,magnitude=-20,axis=2,duration=12"
RELEASE = "fake fault push,magnitude=0,axis=2"  # a new push replaces the last one


def dashboard(host: str, line: str) -> str:
    with socket.create_connection((host, 29999), timeout=10.0) as s:
        f = s.makefile("rw")
        f.readline()
        f.write(line + "\n")
        f.flush()
        return f.readline().strip()


def press_test(host: str, *sets: str) -> tuple[int, str, str]:
    """Run ``check --press-test``; push when it asks. (exit status, stdout, stderr)."""
    cmd = [sys.executable, "-m", "ur_surface.cli", "check", "--config", "config/paper.yaml",
           "--robot-ip", host, "--window", "1", "--press-test"]
    for s in sets:
        cmd += ["--set", s]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    err = []
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    t_end = time.monotonic() + 120.0
    pushed = False
    while time.monotonic() < t_end and not pushed and proc.poll() is None:
        if sel.select(timeout=0.5):
            line = proc.stderr.readline()
            err.append(line)
            if PROMPT in line:
                reply = dashboard(host, PUSH)
                assert "push injected" in reply, reply
                pushed = True
    sel.close()
    out, rest = proc.communicate(timeout=120)
    assert "injected" in dashboard(host, RELEASE)  # hands off for the next test
    assert pushed, "".join(err) + rest
    return proc.returncode, out, "".join(err) + rest


def press_line(out: str) -> str:
    return next(x for x in out.splitlines() if "press test" in x)


def test_press_test_against_the_fake(fake_robot) -> None:
    host = fake_robot.host
    code, out, err = press_test(host)
    line = press_line(out)
    assert code == 0 and line.startswith("PASS"), out + err
    assert re.search(r"push of (19|20|21|22) N", line), line  # 20 N and the sensor's noise
    assert "sign and frame as configured" in line

    # the wrong sign: the push reads away from the flange
    code, out, err = press_test(host, "robot.force_sign=-1")
    line = press_line(out)
    assert code == 1 and line.startswith("FAIL"), out + err
    assert "the sign is reversed: set robot.force_sign: 1" in line

    # a config TCP turned 90 deg about the flange x: the push is along that tool's y, not z
    code, out, err = press_test(host, "robot.tcp_offset_flange=[0, 0, 0.1, 1.5707963, 0, 0]")
    line = press_line(out)
    assert code == 1 and line.startswith("FAIL"), out + err
    assert "mostly along the tool y, not z" in line and "robot.tcp_offset_flange" in line
