"""Camera rendering in a separate process, so that rendering never blocks physics.

PyBullet's software renderer takes hundreds of milliseconds per frame and holds the interpreter
while it draws; the simulator therefore keeps a second copy of the scenario in a worker process
(``python -m friction_walk.sim.render_worker``), sends it the robot's configuration, and picks the
frames up when they are ready. Messages are length-prefixed ``.npz`` archives over the worker's
stdin/stdout, loaded without pickles.
"""

from __future__ import annotations

import io
import json
import os
import select
import struct
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.sim.camera import CameraModel


class RenderWorkerError(FrictionWalkError):
    """The render process failed or died."""


@dataclass(frozen=True)
class StereoFrame:
    """What the head camera saw at sim time ``stamp`` [s]."""

    stamp: float
    left_rgb: np.ndarray  # (H, W, 3) uint8
    right_rgb: np.ndarray | None
    depth: np.ndarray  # (H, W) float32 [m], NaN = nothing; left camera's optical depth
    labels: np.ndarray  # (H, W) uint8 ground-truth material ids (255 = none)
    left_pose: np.ndarray  # 4x4 world pose of the left optical frame
    right_pose: np.ndarray
    camera: CameraModel


# -- framing ------------------------------------------------------------------------------------

def _write(stream, **arrays) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    data = buf.getvalue()
    stream.write(struct.pack("<Q", len(data)) + data)
    stream.flush()


def _read_exact(stream, n: int) -> bytes:
    out = b""
    while len(out) < n:
        chunk = stream.read(n - len(out))
        if not chunk:
            raise EOFError("render worker pipe closed")
        out += chunk
    return out


def _read(stream) -> dict[str, np.ndarray]:
    (n,) = struct.unpack("<Q", _read_exact(stream, 8))
    with np.load(io.BytesIO(_read_exact(stream, n)), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


# -- the worker process -------------------------------------------------------------------------

def _serve(scenario_path: str, camera: CameraModel, with_right: bool) -> None:
    """Build the world once, then render each (stamp, q) read from stdin."""
    from friction_walk.scenario import load_scenario
    from friction_walk.sim.world import SimWorld

    # The frame stream gets its own descriptor; fd 1 then points at stderr, so that whatever
    # PyBullet's C code prints goes to the log instead of into the stream.
    sys.stdout.flush()
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    inp = sys.stdin.buffer
    try:
        world = SimWorld.build(load_scenario(scenario_path))
    except Exception as exc:  # noqa: BLE001 - reported to the parent as a one-line error
        _write(out, kind=np.array("error"), message=np.array(f"{type(exc).__name__}: {exc}"))
        return
    _write(out, kind=np.array("ready"))
    while True:
        try:
            req = _read(inp)
        except EOFError:
            break
        try:
            q = req["q"]
            if float(req["changes_clock"]) >= 0.0:  # the scenario's changes, on their clock (SimWorld.changes_from)
                world.apply_changes(float(req["changes_clock"]))
            world.body.reset(q)
            left = world.render_camera("left", camera, q)
            right = world.render_camera("right", camera, q) if with_right else None
            _write(out, kind=np.array("frame"), stamp=req["stamp"], left_rgb=left.rgb, depth=left.depth,
                   labels=world.label_image(left.segmentation), left_pose=left.pose,
                   right_rgb=right.rgb if right is not None else np.zeros((0, 0, 3), np.uint8),
                   right_pose=right.pose if right is not None else left.pose)
        except Exception as exc:  # noqa: BLE001
            _write(out, kind=np.array("error"), message=np.array(f"{type(exc).__name__}: {exc}"))
    world.close()


class RenderWorker:
    """A render process for one scenario. ``request`` one frame at a time, ``poll`` for it."""

    def __init__(self, scenario_path: Path | str, camera: CameraModel, with_right: bool = True,
                 start_timeout: float = 120.0) -> None:
        self.camera = camera
        args = json.dumps({"scenario": str(scenario_path), "camera": asdict(camera), "with_right": with_right})
        self._proc = subprocess.Popen([sys.executable, "-m", "friction_walk.sim.render_worker", args],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=dict(os.environ))
        self.busy = False
        reply = self._receive(start_timeout)
        if reply is None:
            self.close()
            raise RenderWorkerError(f"render process did not start within {start_timeout} s")
        if str(reply["kind"]) != "ready":
            self.close()
            raise RenderWorkerError(f"render process failed: {reply['message']}")

    def _receive(self, timeout: float) -> dict[str, np.ndarray] | None:
        ready, _, _ = select.select([self._proc.stdout], [], [], timeout)
        if not ready:
            if self._proc.poll() is not None:
                raise RenderWorkerError(f"render process exited with code {self._proc.returncode}")
            return None
        try:
            return _read(self._proc.stdout)
        except EOFError:
            raise RenderWorkerError(f"render process died (exit code {self._proc.wait()})") from None

    def request(self, stamp: float, q: np.ndarray, changes_clock: float | None = None) -> bool:
        """Ask for a frame of configuration ``q`` at ``stamp``, the world as the scenario's changes
        make it at ``changes_clock`` [s] (default ``stamp``; negative: none yet); False (nothing
        sent) while busy."""
        if self.busy:
            return False
        clock = float(stamp if changes_clock is None else changes_clock)
        try:
            _write(self._proc.stdin, stamp=np.array(float(stamp)), q=np.asarray(q, dtype=float),
                   changes_clock=np.array(clock))
        except (BrokenPipeError, OSError):
            raise RenderWorkerError("render process is gone") from None
        self.busy = True
        return True

    def poll(self, timeout: float = 0.0) -> StereoFrame | None:
        """The requested frame if it is ready (waiting up to ``timeout`` [s]), else None."""
        if not self.busy:
            return None
        reply = self._receive(timeout)
        if reply is None:
            return None
        self.busy = False
        if str(reply["kind"]) == "error":
            raise RenderWorkerError(f"rendering failed: {reply['message']}")
        right = reply["right_rgb"]
        return StereoFrame(float(reply["stamp"]), reply["left_rgb"], right if right.size else None, reply["depth"],
                           reply["labels"], reply["left_pose"], reply["right_pose"], self.camera)

    def close(self) -> None:
        if self._proc.poll() is None:
            try:
                self._proc.stdin.close()
            except OSError:
                pass
            try:
                self._proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        for stream in (self._proc.stdin, self._proc.stdout):
            try:
                stream.close()
            except OSError:
                pass

    def __enter__(self) -> "RenderWorker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


if __name__ == "__main__":
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent ends the worker by closing its stdin
    spec = json.loads(sys.argv[1])
    _serve(spec["scenario"], CameraModel(**spec["camera"]), bool(spec["with_right"]))
