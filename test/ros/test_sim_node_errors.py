"""The sim node with a bad ~scenario: one clear fatal line and exit code 1, not a traceback loop.

Runs the node against a real roscore started by the test, on a port of its own.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def roscore(tmp_path_factory):
    port = _free_port()
    env = {**os.environ, "ROS_MASTER_URI": f"http://localhost:{port}", "ROS_HOSTNAME": "localhost",
           "ROS_LOG_DIR": str(tmp_path_factory.mktemp("roslog"))}
    proc = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 30
    while time.time() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("localhost", port)) == 0:
                break
        time.sleep(0.2)
    else:
        proc.kill()
        pytest.fail("roscore did not start")
    yield env
    proc.terminate()
    proc.wait(timeout=20)


@pytest.mark.parametrize("scenario, message", [
    ("", "parameter ~scenario is not set"),
    ("/no/such/file.yaml", "cannot read scenario /no/such/file.yaml"),
])
def test_bad_scenario_parameter_gives_one_clear_error(roscore, scenario, message):
    res = subprocess.run([sys.executable, str(ROOT / "nodes" / "sim_node"), f"_scenario:={scenario}"], env=roscore,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 1
    out = res.stdout + res.stderr
    assert message in out
    assert "Traceback" not in out
