"""End-to-end benchmark of the perception chain on bag replay: perception.launch (the shipped model,
default settings, and the C++ mesh node) on a ROS master of its own; the frames of a bag fixture
sent at ``--rate`` (default 10 Hz; 30 Hz is a camera's rate), stamped with the wall clock when sent, at the bag's size and resized. Per frame:
camera stamp -> /friction/cloud arrival and -> /friction/mesh arrival (wall clock, this process
receiving), mesh after cloud; and the cloud rate sustained (frames the node cannot keep up with are
dropped, newest first, by design).

Targets (DESIGN.md section 7): clouds >= 20 Hz sustained at 320x240 (sent at 30 Hz), >= 2 Hz at 640x480;
the mesh <= 20 ms. Also printed: the CPU each process spent per cloud out (where a 2-core machine's time goes).

Usage: python bench/bench_latency.py [--bag BAG] [--sizes native 320x240 640x480] [--frames 50] [--rate 10]
       [perception.launch NAME:=VALUE ...]  (e.g. workers:=1 flip_average:=false)
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from friction_walk.benchmarking import machine_info

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "rosbag_fixtures" / "lab_cloth.bag"
RATE_HZ = 10.0  # default of --rate: frames sent per second
WARMUP_FRAMES = 10  # sent at each size before measuring (first calls at a new size are slower)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def read_frames(bag_path: Path):
    """[(rgb HxWx3 uint8, depth HxW float32 m, CameraModel, frame_id)] of the bag, by stamp."""
    import rosbag
    from friction_walk.ros.conversions import camera_model_from_info, depth_to_meters, msg_to_image

    by_stamp: dict[float, dict] = {}
    with rosbag.Bag(str(bag_path)) as bag:
        for topic, msg, _ in bag.read_messages(["/multisense/left/image_rect_color", "/multisense/depth",
                                                "/multisense/left/camera_info"]):
            by_stamp.setdefault(msg.header.stamp.to_sec(), {})[topic] = msg
    frames = []
    for t in sorted(by_stamp):
        m = by_stamp[t]
        if len(m) < 3:
            continue
        img = m["/multisense/left/image_rect_color"]
        rgb = msg_to_image(img, ("rgb8", "bgr8"))
        if img.encoding == "bgr8":
            rgb = np.ascontiguousarray(rgb[..., ::-1])
        frames.append((rgb, depth_to_meters(m["/multisense/depth"]),
                       camera_model_from_info(m["/multisense/left/camera_info"]), img.header.frame_id or "camera"))
    if not frames:
        raise SystemExit(f"bench_latency: no frame with image, depth and camera_info in {bag_path}")
    return frames


def resized(frames, width: int, height: int):
    """The frames at width x height (area-averaged colour, nearest depth) with scaled intrinsics."""
    import cv2

    out = []
    for rgb, depth, cam, frame_id in frames:
        sx, sy = width / cam.width, height / cam.height
        cam2 = dataclasses.replace(cam, width=width, height=height, fx=cam.fx * sx, fy=cam.fy * sy,
                                   cx=(cam.cx + 0.5) * sx - 0.5, cy=(cam.cy + 0.5) * sy - 0.5)
        out.append((cv2.resize(rgb, (width, height), interpolation=cv2.INTER_AREA),
                    cv2.resize(depth, (width, height), interpolation=cv2.INTER_NEAREST), cam2, frame_id))
    return out


def stamp_of(raw: bytes) -> float:
    """The header stamp of a serialized message that starts with a std_msgs/Header (seq, secs, nsecs)."""
    _, secs, nsecs = struct.unpack_from("<3I", raw, 0)
    return secs + nsecs * 1e-9


class Receiver:
    """Arrival wall times of /friction/cloud and /friction/mesh by header stamp, taken as raw bytes
    (rospy.AnyMsg: no Python deserialization of a 600 k-triangle mesh in the way)."""

    def __init__(self):
        import rospy

        self.lock = threading.Lock()
        self.arrivals: dict[str, dict[float, float]] = {"cloud": {}, "mesh": {}}
        # buff_size is rospy's recv() size: 4 MB; 128 MB made each recv allocate that much, and the
        # 20 MB meshes of 640x480 clouds arrive ~100 ms later
        self.subs = [rospy.Subscriber(f"/friction/{name}", rospy.AnyMsg, self._cb(name), queue_size=20,
                                      buff_size=2 ** 22, tcp_nodelay=True) for name in self.arrivals]

    def _cb(self, name):
        def cb(msg):
            t = time.time()
            with self.lock:
                self.arrivals[name][round(stamp_of(msg._buff), 6)] = t
        return cb

    def got(self, name: str) -> dict[float, float]:
        with self.lock:
            return dict(self.arrivals[name])


def send_frames(pubs, frames, n: int, rate_hz: float) -> dict[float, float]:
    """Publishes n frames (cycling) at rate_hz, each stamped with the wall clock; {stamp: sent}."""
    import rospy
    from friction_walk.ros.conversions import camera_info_msg, image_to_msg

    msgs = [(image_to_msg(rgb, "rgb8", rospy.Time(0), fid), image_to_msg(depth, "32FC1", rospy.Time(0), fid),
             camera_info_msg(cam, rospy.Time(0), fid)) for rgb, depth, cam, fid in frames]
    sent = {}
    t_next = time.time()
    for k in range(n):
        t_next += 1.0 / rate_hz
        img, depth, info = msgs[k % len(msgs)]
        now = time.time()
        stamp = rospy.Time.from_sec(now)
        for m in (img, depth, info):
            m.header.stamp = stamp
        pubs["info"].publish(info)
        pubs["depth"].publish(depth)
        pubs["image"].publish(img)
        sent[round(stamp.to_sec(), 6)] = now
        time.sleep(max(0.0, t_next - time.time()))
    return sent


def stats_ms(values) -> str:
    if len(values) == 0:
        return "   n/a"
    v = 1e3 * np.asarray(values)
    return f"median {np.median(v):6.0f} ms, p90 {np.percentile(v, 90):6.0f} ms"


class NodeReports:
    """The mesh node's reports of its own time per cloud (it logs one every 5 s), from /rosout_agg."""

    PATTERN = re.compile(r"friction_mesh: (\d+)x(\d+) cloud -> (\d+) triangles; ([\d.]+) ms per cloud "
                         r"\(median of the last (\d+)\)")

    def __init__(self):
        import rospy
        from rosgraph_msgs.msg import Log

        self.reports: list[tuple[int, int, int, float, int]] = []
        self.sub = rospy.Subscriber("/rosout_agg", Log, self._cb, queue_size=100)

    def _cb(self, msg) -> None:
        m = self.PATTERN.search(msg.msg)
        if m:
            w, h, tris, ms, n = m.groups()
            self.reports.append((int(w), int(h), int(tris), float(ms), int(n)))

    def last(self, width: int, height: int) -> str:
        found = [r for r in self.reports if r[:2] == (width, height)]
        if not found:
            return "no report"
        _, _, tris, ms, n = found[-1]
        return f"{ms:.1f} ms per cloud, median of {n} ({tris} triangles)"


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] a process has used so far (0 once it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().split(")")[-1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def measure(pubs, receiver: Receiver, reports: NodeReports, frames, label: str, n: int,
            rate_hz: float = RATE_HZ, pids: dict[int, str] | None = None) -> None:
    send_frames(pubs, frames, WARMUP_FRAMES, rate_hz)
    time.sleep(1.5)
    watched = {**(pids or {}), os.getpid(): "this sender"}
    cpu0 = {p: cpu_seconds(p) for p in watched}
    sent = send_frames(pubs, frames, n, rate_hz)
    cpu = {p: cpu_seconds(p) - cpu0[p] for p in watched}  # over the frames sent
    deadline = time.time() + 15.0  # the last frames' outputs
    last = max(sent)
    while time.time() < deadline and last not in receiver.got("mesh"):  # the newest frame is never dropped
        time.sleep(0.1)
    time.sleep(1.0)
    clouds, meshes = receiver.got("cloud"), receiver.got("mesh")
    cloud_lat = [clouds[s] - t for s, t in sent.items() if s in clouds]
    mesh_lat = [meshes[s] - t for s, t in sent.items() if s in meshes]
    mesh_after = [meshes[s] - clouds[s] for s in sent if s in meshes and s in clouds]
    arrivals = sorted(clouds[s] for s in sent if s in clouds)
    window = max(sent.values()) - min(sent.values()) + 1.0 / rate_hz
    rate = len(arrivals) / window
    steady = (len(arrivals) - 1) / (arrivals[-1] - arrivals[0]) if len(arrivals) > 2 else float("nan")
    h, w = frames[0][0].shape[:2]
    print(f"{label} {w}x{h}: {len(sent)} frames sent at {rate_hz:g} Hz, {len(arrivals)} clouds, "
          f"{sum(s in meshes for s in sent)} meshes back")
    print(f"  clouds {rate:5.1f} Hz sustained ({steady:.1f} Hz between the first and the last)")
    print(f"  camera stamp -> /friction/cloud: {stats_ms(cloud_lat)}")
    print(f"  camera stamp -> /friction/mesh:  {stats_ms(mesh_lat)}")
    print(f"  /friction/cloud -> /friction/mesh: {stats_ms(mesh_after)}; in the mesh node: {reports.last(w, h)}")
    # where a 2-core machine's time goes: CPU per cloud out, by process (the cloud rate is what the
    # cores can do once this sum reaches cores / rate)
    busy = sorted(((v, watched[p]) for p, v in cpu.items() if v > 0.01), reverse=True)
    per = ", ".join(f"{name.split('/')[-1]} {1e3 * v / max(len(arrivals), 1):.0f} ms" for v, name in busy)
    print(f"  CPU per cloud out ({os.cpu_count()} cores): {per}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--bag", type=Path, default=BAG)
    parser.add_argument("--sizes", nargs="+", default=["native", "320x240", "640x480"],
                        help="'native' (the bag's size) or WxH")
    parser.add_argument("--frames", type=int, default=50, help="frames measured per size (after a warm-up)")
    parser.add_argument("--rate", type=float, default=RATE_HZ,
                        help=f"[Hz] frames sent per second (default {RATE_HZ:g}; the cloud rate shown cannot exceed it)")
    parser.add_argument("--startup-timeout", type=float, default=240.0, help="[s] for the launch to subscribe")
    parser.add_argument("launch_args", nargs="*", metavar="NAME:=VALUE",
                        help="perception.launch arguments, e.g. workers:=1 flip_average:=false (default: none)")
    args = parser.parse_args()
    bad = [a for a in args.launch_args if ":=" not in a]
    if bad:
        parser.error(f"launch arguments are NAME:=VALUE, got {bad}")
    if not args.rate > 0:
        parser.error(f"--rate must be > 0 Hz, got {args.rate}")
    print(f"machine: {machine_info()}, load average {os.getloadavg()[0]:.2f}")

    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}", ROS_HOSTNAME="localhost")
    log_dir = Path(tempfile.mkdtemp(prefix="bench_latency_"))
    env["ROS_LOG_DIR"] = str(log_dir)
    os.environ.update(ROS_MASTER_URI=env["ROS_MASTER_URI"], ROS_HOSTNAME="localhost", ROS_LOG_DIR=str(log_dir))
    log = open(log_dir / "roslaunch.log", "w")
    launch = subprocess.Popen(["roslaunch", "-p", str(port), "friction_walk", "perception.launch", *args.launch_args], env=env,
                              stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)
    ok, pids = False, {}
    try:
        ok = run(args, launch, log_dir, pids)
    finally:
        stop(launch, pids)
        log.close()
    if not ok:
        sys.exit(1)


def started_pids() -> dict[int, str]:
    """{pid: name} of the master and the nodes of this master but this one: what roslaunch started."""
    import xmlrpc.client

    import rosgraph
    import rosnode
    import rospy

    master = rosgraph.Master(rospy.get_name())
    pids = {master.getPid(): "rosmaster"}
    for name in rosnode.get_node_names():
        if name == rospy.get_name():
            continue
        try:
            code, _, pid = xmlrpc.client.ServerProxy(rosnode.get_api_uri(master, name)).getPid(rospy.get_name())
            if code == 1:
                pids[pid] = name
        except (OSError, rosnode.ROSNodeIOException, xmlrpc.client.Error):
            pass
    return pids


def run(args, launch: subprocess.Popen, log_dir: Path, pids: dict[int, str]) -> bool:
    import rosgraph
    import rospy
    from sensor_msgs.msg import CameraInfo, Image

    frames = read_frames(args.bag)
    deadline = time.time() + 30.0
    while not rosgraph.is_master_online():
        if time.time() > deadline or launch.poll() is not None:
            print(f"bench_latency: no ROS master came up (log: {log_dir / 'roslaunch.log'})", file=sys.stderr)
            return False
        time.sleep(0.2)
    rospy.init_node("bench_latency", anonymous=True, disable_signals=True)
    receiver = Receiver()
    reports = NodeReports()
    pubs = {"image": rospy.Publisher("/multisense/left/image_rect_color", Image, queue_size=10),
            "depth": rospy.Publisher("/multisense/depth", Image, queue_size=10),
            "info": rospy.Publisher("/multisense/left/camera_info", CameraInfo, queue_size=10)}
    t0 = time.time()
    deadline = t0 + args.startup_timeout  # the node subscribes once warmed up (model, numba)
    while min(p.get_num_connections() for p in pubs.values()) == 0 or \
            any(s.get_num_connections() == 0 for s in receiver.subs):
        if time.time() > deadline or launch.poll() is not None:
            print(f"bench_latency: perception.launch did not come up in {args.startup_timeout:.0f} s "
                  f"(log: {log_dir / 'roslaunch.log'})", file=sys.stderr)
            return False
        time.sleep(0.2)
    pids.update(started_pids())
    settings = " ".join(args.launch_args) or "default settings"
    print(f"perception.launch up in {time.time() - t0:.1f} s (shipped model, {settings}); "
          f"bag {args.bag.name}, {len(frames)} frames")
    native = frames[0][0].shape[1], frames[0][0].shape[0]
    for size in args.sizes:
        if size == "native":
            measure(pubs, receiver, reports, frames, "bag size", args.frames, args.rate, pids)
        else:
            w, h = (int(v) for v in size.lower().split("x"))
            label = "bag size" if (w, h) == native else "resized"
            measure(pubs, receiver, reports, resized(frames, w, h), label, args.frames, args.rate, pids)
    rospy.signal_shutdown("done")
    return True


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def stop(launch: subprocess.Popen, pids: dict[int, str]) -> None:
    """Stops roslaunch (SIGINT: it shuts its nodes and master down), then by pid whatever of those it
    left running (roslaunch puts each in a session of its own), then roslaunch's process group."""
    if launch.poll() is None:
        try:
            os.killpg(launch.pid, signal.SIGINT)
            launch.wait(timeout=30)
        except (subprocess.TimeoutExpired, ProcessLookupError):
            pass
    for sig, wait in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 1.0)):
        left = [p for p in pids if alive(p)]
        for pid in left:
            print(f"bench_latency: {pids[pid]} (pid {pid}) still running: {sig.name}", file=sys.stderr)
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        if left:
            time.sleep(wait)
    try:
        os.killpg(launch.pid, signal.SIGKILL)  # roslaunch itself and its own children, if still there
    except (ProcessLookupError, PermissionError):
        pass
    try:
        launch.wait(timeout=10)
    except subprocess.TimeoutExpired:
        print(f"bench_latency: roslaunch (pid {launch.pid}) did not exit", file=sys.stderr)


if __name__ == "__main__":
    main()
