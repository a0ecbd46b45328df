"""rviz draws the friction cloud: rviz with config/friction.rviz on a virtual screen (Xvfb, software
OpenGL) while a lab bag replays through perception; the screen is read back and must show the
cloud's friction colours in the 3-D view. The picture is kept as out/rviz.png (the README's)."""

from __future__ import annotations

import os
import socket
import struct
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "models" / "segnet_default.pt"
W, H = 1280, 800


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def _free_display() -> int:
    for n in range(90, 200):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    raise RuntimeError("no free X display number")


def read_xwd(path: Path) -> np.ndarray:
    """The screen of an Xvfb -fbdir dump (XWD, 32-bit TrueColor) as an RGB array."""
    raw = path.read_bytes()
    header = struct.unpack(">25I", raw[:100])
    header_size, width, height, bytes_per_line, ncolors = header[0], header[4], header[5], header[12], header[19]
    offset = header_size + 12 * ncolors
    px = np.frombuffer(raw[offset:offset + bytes_per_line * height], np.uint8).reshape(height, bytes_per_line)
    bgrx = px[:, :width * 4].reshape(height, width, 4)
    return np.ascontiguousarray(bgrx[:, :, 2::-1])


def _wait_for_master(port: int, roscore: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until the master answers on ``port``: a fixed sleep loses the race on a loaded machine, and
    roslaunch would then start a master of its own that rviz never finds."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        assert roscore.poll() is None, "roscore exited"
        try:
            with socket.create_connection(("localhost", port), timeout=1.0):
                return
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"roscore did not answer on port {port} within {timeout:.0f} s")


def _wait_for_display(display: int, xvfb: subprocess.Popen, timeout: float = 30.0) -> None:
    """Until the X server accepts connections: rviz started before it is ready can crash in GL setup."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        assert xvfb.poll() is None, "Xvfb exited"
        try:
            with socket.socket(socket.AF_UNIX) as s:
                s.connect(f"/tmp/.X11-unix/X{display}")
                return
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"Xvfb :{display} did not accept connections within {timeout:.0f} s")


def _tail(path: Path, lines: int = 40) -> str:
    """The last lines of a log (rosbag play redraws its status line with carriage returns)."""
    text = path.read_bytes()[-20000:].decode(errors="replace").replace("\r", "\n")
    return "\n".join([ln for ln in text.splitlines() if ln.strip()][-lines:])


@pytest.mark.slow
def test_rviz_shows_the_friction_cloud(tmp_path):
    display, port = _free_display(), _free_port()
    fb = tmp_path / "fb"
    fb.mkdir()
    env = {**os.environ, "DISPLAY": f":{display}", "LIBGL_ALWAYS_SOFTWARE": "1",
           "ROS_MASTER_URI": f"http://localhost:{port}", "ROS_HOSTNAME": "localhost",
           "ROS_LOG_DIR": str(tmp_path / "log")}
    procs = [subprocess.Popen(["Xvfb", f":{display}", "-screen", "0", f"{W}x{H}x24", "-fbdir", str(fb), "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        _wait_for_display(display, procs[0])
        procs.append(subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        _wait_for_master(port, procs[-1])
        log = tmp_path / "roslaunch.log"
        with log.open("wb") as sink:  # the child keeps its own descriptor
            procs.append(subprocess.Popen(["roslaunch", "friction_walk", "replay.launch", "rviz:=true", "loop:=true",
                                           "delay:=8", f"model:={MODEL}"], env=env, stdin=subprocess.DEVNULL,
                                          stdout=sink, stderr=subprocess.STDOUT))
        view = None
        deadline = time.time() + 300  # a cold start (numba compiles) on a loaded machine takes a while
        while time.time() < deadline:
            time.sleep(5.0)
            shot = read_xwd(fb / "Xvfb_screen0")
            view = shot[80:770, 370:1260].astype(int)  # the 3-D view of the rviz layout
            saturation = view.max(axis=2) - view.min(axis=2)
            if (saturation > 80).mean() > 0.05:
                break
        assert view is not None
        out = ROOT / "out"
        out.mkdir(exist_ok=True)
        cv2.imwrite(str(out / "rviz.png"), shot[:, :, ::-1])
        saturation = view.max(axis=2) - view.min(axis=2)
        assert view.std() > 10, f"the 3-D view is uniform: nothing drawn; roslaunch said:\n{_tail(log)}"
        assert (saturation > 80).mean() > 0.05, \
            f"no friction colours (rainbow of friction_quantile) in the 3-D view; roslaunch said:\n{_tail(log)}"
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
