"""slip_pipeline supervision: a dying node stops the graph loudly; signals stop it cleanly."""

import signal
import subprocess
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parents[3] / "config"


def ingest_node(tmp_path: Path, label: str, namespace: str, params: bool = True,
                extra: str = "") -> str:
    """A graph entry: an imu_ingest named after the test (pgrep finds its processes)."""
    tag = tmp_path.name.replace("-", "_")
    lines = [f"  - label: {label}", "    package: slip_detection", "    executable: imu_ingest",
             f"    namespace: {namespace}", f"    name: imu_ingest_{tag}"]
    lines += [f"    params: [{CONFIG / 'imu_ingest.yaml'}]"] if params else []
    lines += [f"    {extra}"] if extra else []
    return "\n".join(lines) + "\n"


def graph(tmp_path: Path, second_ns: str) -> Path:
    p = tmp_path / "pipeline_t.yaml"
    p.write_text("graph: t\nnodes:\n" + ingest_node(tmp_path, "good", "/left")
                 + ingest_node(tmp_path, "bad", second_ns, params=False))
    return p


def test_dead_node_stops_the_graph_and_is_named(tmp_path, ros_env):
    # /middle is not a leg side: imu_ingest exits with a configuration error
    proc = subprocess.run(["slip_pipeline", "launch", str(graph(tmp_path, "/middle"))],
                          env=ros_env, capture_output=True, text=True, timeout=90)
    assert proc.returncode == 1
    assert "node 'bad' (slip_detection/imu_ingest) died with exit code 2" in proc.stderr
    assert "configuration error" in proc.stderr
    assert "'middle'" in proc.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_is_forwarded_and_nodes_stop(tmp_path, ros_env, sig):
    proc = subprocess.Popen(["slip_pipeline", "launch", str(graph(tmp_path, "/right"))],
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    deadline = time.monotonic() + 60
    lines = []
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        lines.append(line)
        if sum("-> /" in x for x in lines) >= 2:  # both nodes logged their start-up line
            break
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, "".join(lines) + out
    assert f"stopped on signal {signal.Signals(sig).name}" in out
    assert "did not stop" not in out
    tag = tmp_path.name.replace("-", "_")
    left = subprocess.run(["pgrep", "-f", f"__node:=imu_ingest_{tag}"], capture_output=True)
    assert left.returncode == 1  # no node process survived


def test_run_resolves_through_the_ament_index(ros_env):
    bad = subprocess.run(["slip_pipeline", "run", "slip_detection", "nope"], env=ros_env,
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0 and "has no executable 'nope'" in bad.stderr
    assert "imu_ingest" in bad.stderr
    missing = subprocess.run(["slip_pipeline", "run", "no_such_pkg", "x"], env=ros_env,
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode != 0 and "not in the ament index" in missing.stderr


def test_nice_is_applied_to_every_node_process(tmp_path, ros_env):
    proc = subprocess.Popen(["slip_pipeline", "launch", str(graph(tmp_path, "/right")),
                             "--nice", "5"], env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    tag = tmp_path.name.replace("-", "_")
    try:
        deadline = time.monotonic() + 60
        lines: list[str] = []
        assert proc.stdout is not None
        while time.monotonic() < deadline and sum("-> /" in x for x in lines) < 2:
            lines.append(proc.stdout.readline())
        pids = subprocess.run(["pgrep", "-f", f"__node:=imu_ingest_{tag}"], capture_output=True,
                              text=True).stdout.split()
        assert len(pids) == 2, "".join(lines)
        for pid in pids:  # field 19 of /proc/PID/stat is the nice value
            nice = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[16])
            assert nice == 5
            autogroup = Path(f"/proc/{pid}/autogroup")  # kernels with sched_autogroup
            if autogroup.exists():
                assert autogroup.read_text().split()[-1] == "5"
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert proc.returncode == 0


def test_rt_priority_makes_the_node_process_sched_fifo(tmp_path, ros_env, sched_fifo_allowed):
    """A node with rt_priority spins with every thread SCHED_FIFO; --no-realtime keeps it off."""
    import os

    p = tmp_path / "pipeline_rt.yaml"
    p.write_text("graph: rt\nnodes:\n"
                 + ingest_node(tmp_path, "rt_node", "/left", extra="rt_priority: 9"))
    can_fifo = sched_fifo_allowed
    for extra, expect in (([], 9 if can_fifo else 0), (["--no-realtime"], 0)):
        proc = subprocess.Popen(["slip_pipeline", "launch", str(p), *extra], env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            assert proc.stdout is not None
            lines: list[str] = []
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not any("-> /" in x for x in lines):
                lines.append(proc.stdout.readline())
            if not extra:  # the priority is applied after the node is made, before it spins
                while time.monotonic() < deadline and not any(
                        "SCHED_FIFO" in x for x in lines):
                    lines.append(proc.stdout.readline())
            else:
                time.sleep(1.0)
            log = "".join(lines)
            if extra:
                assert "real-time" not in log and "SCHED_FIFO" not in log
            else:
                assert ("real-time: SCHED_FIFO priority 9, GIL switch interval 1 ms" in log
                        if can_fifo else "CAP_SYS_NICE" in log), log
            # the node process: the launcher's child (a process group of one node when it
            # is real-time, the node's own executable otherwise)
            pids = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
            assert len(pids) == 1, log
            tids = os.listdir(f"/proc/{pids[0]}/task")
            prios = {os.sched_getparam(int(t)).sched_priority for t in tids}
            fifo = {os.sched_getscheduler(int(t)) == os.SCHED_FIFO for t in tids}
            assert prios == {expect} and fifo == {bool(expect)}, (tids, prios)
        finally:
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=30)
        assert proc.returncode == 0
