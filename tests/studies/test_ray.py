"""The Ray engine, for real (Ray is a test dependency: no importorskip)."""
import pytest
from study_helpers import assert_same_table, quick

from urvm_mj.cli import main
from urvm_mj.studies import run_study


@pytest.mark.slow
def test_ray_auto_gives_the_local_table(tmp_path, capsys):
    local, _ = run_study(quick(), tmp_path / "local", samples=2, workers=1, progress=False)
    argv = ["study", "run", "coupling", "--out", str(tmp_path / "ray"), "--samples", "2", "--duration", "1",
            "--ray", "--workers", "2", "--chunk", "1", "--quiet"]
    assert main(argv) == 0, capsys.readouterr().err
    assert_same_table(local, tmp_path / "ray" / "coupling")


def _free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _task_workers():
    """Pids of Ray worker processes running a chunk of samples (their title is ray::_chunk_task)."""
    import os
    out = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as f:
                    if f.read().startswith(b"ray::_chunk_task"):
                        out.append(int(pid))
            except OSError:
                pass
    return out


@pytest.mark.slow
def test_a_ray_cluster_losing_a_worker_still_gives_the_local_table(tmp_path):
    # a head on 127.0.0.1 with 2 CPUs, a study of 20 samples through --ray 127.0.0.1:PORT, one worker
    # process killed by its pid while tasks are in flight: Ray runs its chunk again, the table is complete,
    # without duplicates and equal to the local one; then ray stop, nothing left running
    import os
    import signal
    import subprocess
    import sys
    import time

    from urvm_mj.studies import read_table
    ray_cli = os.path.join(os.path.dirname(sys.executable), "ray")
    port = _free_port()
    start = subprocess.run([ray_cli, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
                            "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats"],
                           capture_output=True, text=True, timeout=120)
    assert start.returncode == 0, start.stderr
    try:
        argv = [sys.executable, "-m", "urvm_mj.cli", "study", "run", "coupling",
                "--out", str(tmp_path / "ray"), "--samples", "20", "--duration", "3", "--chunk", "2",
                "--ray", f"127.0.0.1:{port}", "--quiet"]
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        killed, t0 = None, time.monotonic()
        while killed is None and proc.poll() is None and time.monotonic() - t0 < 120:
            pids = _task_workers()
            if pids:
                killed = pids[0]
                os.kill(killed, signal.SIGKILL)
            time.sleep(0.02)
        out, err = proc.communicate(timeout=300)
        assert killed is not None, f"no task worker seen to kill: {err}"
        assert proc.returncode == 0, err
    finally:
        stop = subprocess.run([ray_cli, "stop"], capture_output=True, text=True, timeout=120)
    assert stop.returncode == 0, stop.stderr
    assert read_table(tmp_path / "ray" / "coupling").column("index").to_pylist() == list(range(20))
    local, _ = run_study(quick(duration=3.0), tmp_path / "local", samples=20, workers=2, progress=False)
    assert_same_table(local, tmp_path / "ray" / "coupling")
    time.sleep(1.0)
    assert not _task_workers()
