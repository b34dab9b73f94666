"""Sinks: a viewer that cannot be spawned still yields the .rrd, a clear message, exit code 0."""
import os
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from urvm_mj import viz
from urvm_mj.viz import sinks


def _no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")


def test_messages_name_the_final_folder_not_the_staging_one(tmp_path):
    assert sinks.shown_path(tmp_path / ".mobile-base.partial" / "recording.rrd") == \
        str(tmp_path / "mobile-base" / "recording.rrd")
    assert sinks.shown_path(tmp_path / "run.rrd") == str(tmp_path / "run.rrd")


def test_display_detection():
    assert not sinks.display_available(env={}, platform="linux")
    assert sinks.display_available(env={"DISPLAY": ":0"}, platform="linux")
    assert sinks.display_available(env={"WAYLAND_DISPLAY": "wayland-0"}, platform="linux")
    assert sinks.display_available(env={}, platform="darwin")


def test_spawn_without_display_writes_the_file_and_says_what_to_do(tmp_path, fixed, read, monkeypatch,
                                                                   capsys):
    _no_display(monkeypatch)
    called = []
    monkeypatch.setattr(sinks.rr, "spawn", lambda *a, **k: called.append(1))
    t0 = time.perf_counter()
    out = viz.record(fixed, tmp_path / "r.rrd", sink="spawn", realtime=True)
    assert time.perf_counter() - t0 < 10          # no viewer wait, no real-time pacing into nothing
    assert not called                             # we did not even try
    err = capsys.readouterr().err
    assert "no display" in err and "--rerun serve" in err and f"rerun {tmp_path / 'r.rrd'}" in err
    q1 = read(out).column("/series/fixed/q/q1", "Scalars:scalars")[1]
    np.testing.assert_array_equal(np.array(q1)[:, 0], fixed.case("fixed")["q"][:, 0])


def test_spawn_failure_falls_back_to_the_file(tmp_path, fixed, read, monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(sinks, "x_server_answers", lambda display, timeout=1.0: True)   # one that answers

    def broken(*a, **k):
        raise RuntimeError("Failed to find Rerun Viewer executable in PATH")
    monkeypatch.setattr(sinks.rr, "spawn", broken)
    viz.record(fixed, tmp_path / "r.rrd", sink="spawn")
    assert "could not spawn a Rerun viewer" in capsys.readouterr().err
    assert "/series/fixed/q/q1" in read(tmp_path / "r.rrd").entities


def test_realtime_with_a_file_only_writes_everything_at_once(tmp_path, fixed, read, capsys):
    viz.record(fixed, tmp_path / "r.rrd", sink="save", realtime=True)
    assert "--realtime paces a live viewer" in capsys.readouterr().err
    _, q1 = read(tmp_path / "r.rrd").column("/series/fixed/q/q1", "Scalars:scalars")
    assert len(q1) == len(fixed.case("fixed")["t"])


def test_unknown_sink_is_refused(tmp_path, fixed):
    with pytest.raises(ValueError, match="rerun sink must be one of save, spawn, serve"):
        viz.record(fixed, tmp_path / "r.rrd", sink="screen")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_paced_stream_prints_url_and_writes_the_same_data(tmp_path, fixed, read, capsys):
    """serve + realtime: the paced slices add up to the same recording as one bulk write."""
    gp, wp = _free_port(), _free_port()
    viz.record(fixed, tmp_path / "paced.rrd", sink="serve", realtime=True, serve_wait=0, grpc_port=gp,
               web_port=wp)
    err = capsys.readouterr().err
    assert f"rerun+http://127.0.0.1:{gp}/proxy" in err and f"http://localhost:{wp}/" in err
    viz.record(fixed, tmp_path / "bulk.rrd")
    a, b = read(tmp_path / "paced.rrd"), read(tmp_path / "bulk.rrd")
    assert a.entities == b.entities
    for p, comp in (("/series/fixed/qd/q1", "Scalars:scalars"),
                    ("/world/fixed/link3", "Transform3D:quaternion")):
        ta, va = a.column(p, comp)
        tb, vb = b.column(p, comp)
        np.testing.assert_array_equal(ta, tb)
        assert va == vb
    # growing paths: the same strips whichever way the run was sliced
    for k in (0,):      # 21 samples: one chunk
        ta, sa = a.column(f"/world/fixed/ee_path/{k}", "LineStrips3D:strips")
        tb, sb = b.column(f"/world/fixed/ee_path/{k}", "LineStrips3D:strips")
        np.testing.assert_array_equal(ta, tb)
        assert sa == sb and len(sa) > 1


@pytest.mark.slow
def test_cli_spawn_without_display_exits_zero(tmp_path):
    """The whole command: fixed-base (10 s simulated) with --rerun spawn and no display."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([sys.executable, "-m", "urvm_mj.cli", "experiment", "fixed-base", "--out",
                        str(tmp_path),
                        "--rerun", "spawn", "--quiet"], env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    rrd = tmp_path / "fixed-base" / "recording.rrd"
    assert rrd.stat().st_size > 10_000
    # names the final path, not the staging one
    assert "no display" in p.stderr and f"rerun {rrd}`" in p.stderr
