"""A Rerun viewer that cannot be reached never costs the data nor hangs: a stale
DISPLAY with ``spawn``, a taken port with ``serve``, a viewer gone by ``close()``. The results are
written, the failing sink is named with what to do, the exit code is 0, and it takes seconds."""
import os
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from urvm_mj import Plant, viz
from urvm_mj.viz import PlantLogger, sinks

# the real CLI on a shortened fixed-base (the registry looks the function up when it runs)
CLI = textwrap.dedent("""
    import functools, sys
    import urvm_mj.experiments.arm_coupling as ac
    ac.fixed_base = functools.partial(ac.fixed_base, duration=0.2)
    from urvm_mj.cli import main
    sys.exit(main(["experiment", "fixed-base", "--out", sys.argv[1], "--quiet"] + sys.argv[2:]))
""")


def _stale_display():
    """A DISPLAY no X server serves here (:99 unless someone runs one there)."""
    n = next(n for n in range(99, 200) if not Path(f"/tmp/.X11-unix/X{n}").exists())
    return f":{n}"


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cli(out, *args, env=None):
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", CLI, str(out), *args], env=env, capture_output=True, text=True,
                       timeout=90)
    return p, time.perf_counter() - t0


def _results_complete(folder, read):
    names = {p.name for p in folder.iterdir()}
    assert {"fixed.npz", "metrics.json", "fig5_2_ee_path.png", "recording.rrd"} <= names, names
    with np.load(folder / "fixed.npz") as z:
        q1 = z["q"][:, 0]
    _, logged = read(folder / "recording.rrd").column("/series/fixed/q/q1", "Scalars:scalars")
    np.testing.assert_array_equal(np.array(logged)[:, 0], q1)     # every sample, footer readable


def _env(**over):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(over)
    return env


def test_spawn_with_a_stale_display_keeps_the_results(tmp_path, read):
    display = _stale_display()
    p, wall = _cli(tmp_path, "--rerun", "spawn", env=_env(DISPLAY=display))
    assert p.returncode == 0, p.stderr
    assert wall < 30
    assert f"no X server answers on DISPLAY={display}" in p.stderr and "'spawn' sink" in p.stderr
    rrd = tmp_path / "fixed-base" / "recording.rrd"
    assert f"`rerun {rrd}`" in p.stderr                 # what to do, with the final path
    _results_complete(tmp_path / "fixed-base", read)


def test_a_spawned_viewer_that_never_listens_falls_back_to_the_file(tmp_path, fixed, read, monkeypatch,
                                                                      capsys):
    """Past the display check (it cannot tell every broken display): the real viewer is spawned,
    cannot open a window and exits; we notice it is not listening (or, when it listened for a
    moment before dying, that its sink failed) and keep writing the file."""
    if sinks.viewer_executable() is None:
        pytest.skip("no rerun viewer executable")
    monkeypatch.setenv("DISPLAY", _stale_display())
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sinks, "x_server_answers", lambda display, timeout=1.0: True)
    t0 = time.perf_counter()
    viz.record(fixed, tmp_path / "r.rrd", sink="spawn", grpc_port=_free_port())
    assert time.perf_counter() - t0 < 30
    err = capsys.readouterr().err
    said = ("the Rerun viewer is not listening on port", "the Rerun 'spawn' sink (the spawned viewer) failed")
    assert any(s in err for s in said), err
    _, q1 = read(tmp_path / "r.rrd").column("/series/fixed/q/q1", "Scalars:scalars")
    np.testing.assert_array_equal(np.array(q1)[:, 0], fixed.case("fixed")["q"][:, 0])


def test_serve_with_the_port_taken_keeps_the_results(tmp_path, read):
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", sinks.GRPC_PORT))
            s.listen()
        except OSError:
            pass          # taken already, by someone else: the case under test all the same
        p, wall = _cli(tmp_path, "--rerun", "serve", env=_env())
    assert p.returncode == 0, p.stderr
    assert wall < 30                                         # and no serving "until Ctrl-C"
    assert f"the 'serve' sink cannot listen: port {sinks.GRPC_PORT} is in use" in p.stderr
    _results_complete(tmp_path / "fixed-base", read)


def test_a_server_that_fails_at_close_is_reported_not_raised(tmp_path, fixed, read, monkeypatch, capsys):
    """The port check passed but the server could not listen after all (taken in between)."""
    monkeypatch.setattr(sinks, "port_free", lambda port, host="0.0.0.0": True)
    with socket.socket() as s:
        s.bind(("0.0.0.0", 0))
        s.listen()
        port = s.getsockname()[1]
        viz.record(fixed, tmp_path / "r.rrd", sink="serve", serve_wait=0, grpc_port=port,
                   web_port=_free_port())
    err = capsys.readouterr().err
    assert "the Rerun 'serve' sink" in err and "failed" in err and "the file is not" in err
    _, q1 = read(tmp_path / "r.rrd").column("/series/fixed/q/q1", "Scalars:scalars")
    np.testing.assert_array_equal(np.array(q1)[:, 0], fixed.case("fixed")["q"][:, 0])


def _logged_run(path, **kw):
    plant = Plant()
    log = PlantLogger(plant, decimation=5, path=path, sink="spawn", **kw)
    for _ in range(50):
        log.step(tau=[2.5, 0.0, 0.0])
    t0 = time.perf_counter()
    log.close()
    return plant, time.perf_counter() - t0


def test_plantlogger_with_a_stale_display_closes_promptly(tmp_path, read, monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", _stale_display())
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    _, wall = _logged_run(tmp_path / "run.rrd")
    assert wall < 5
    assert "'spawn' sink starts no Rerun viewer" in capsys.readouterr().err
    ts, _ = read(tmp_path / "run.rrd").column("/series/run/q/q1", "Scalars:scalars")
    assert len(ts) == 10


def test_a_viewer_gone_by_close_costs_a_bounded_wait(tmp_path, read, monkeypatch, capsys):
    """The viewer was there at spawn and is gone (nothing listens on its port): rerun's own flush
    would wait for it forever; ours gives up after FLUSH_TIMEOUT and the file is complete."""
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sinks, "x_server_answers", lambda display, timeout=1.0: True)
    monkeypatch.setattr(sinks.rr, "spawn", lambda **k: None)
    monkeypatch.setattr(sinks, "_connects", lambda host, port, timeout=1.0: True)
    monkeypatch.setattr(sinks, "FLUSH_TIMEOUT", 2.0)
    _, wall = _logged_run(tmp_path / "run.rrd", grpc_port=_free_port())   # nothing listens there
    assert wall < 20
    err = capsys.readouterr().err
    assert "the Rerun 'spawn' sink" in err and "failed" in err
    ts, _ = read(tmp_path / "run.rrd").column("/series/run/q/q1", "Scalars:scalars")
    assert len(ts) == 10


def test_display_probe_tells_a_live_x_server_from_a_stale_one():
    """A listening socket where X would be (the TCP port 6000 + N, and Linux's abstract unix
    socket) answers; the same display without it does not; an unparsable one is not judged."""
    for n in range(150, 200):
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", 6000 + n))
            except OSError:
                continue
            s.listen()
            assert sinks.x_server_answers(f"127.0.0.1:{n}.0")
        assert not sinks.x_server_answers(f"127.0.0.1:{n}")
        break
    if sys.platform == "linux":
        n = int(_stale_display()[1:])
        assert not sinks.x_server_answers(f":{n}") and not sinks.x_server_answers(f"unix:{n}")
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            s.bind(f"\0/tmp/.X11-unix/X{n}")
            s.listen()
            assert sinks.x_server_answers(f":{n}")
    assert sinks.x_server_answers("/private/tmp/com.apple.launchd.x/org.xquartz:0")


def test_a_paced_stream_whose_viewer_is_gone_finishes_as_a_file(tmp_path, fixed, read, monkeypatch,
                                                                     capsys):
    """realtime=True flushes every slice: the first failing flush is reported (once), the rest of
    the run goes to the file without pacing or further waits."""
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sinks, "x_server_answers", lambda display, timeout=1.0: True)
    monkeypatch.setattr(sinks.rr, "spawn", lambda **k: None)
    monkeypatch.setattr(sinks, "_connects", lambda host, port, timeout=1.0: True)
    monkeypatch.setattr(sinks, "FLUSH_TIMEOUT", 2.0)
    t0 = time.perf_counter()
    viz.record(fixed, tmp_path / "r.rrd", sink="spawn", realtime=True, grpc_port=_free_port())
    assert time.perf_counter() - t0 < 20
    assert capsys.readouterr().err.count("the Rerun 'spawn' sink") == 1
    _, q1 = read(tmp_path / "r.rrd").column("/series/fixed/q/q1", "Scalars:scalars")
    np.testing.assert_array_equal(np.array(q1)[:, 0], fixed.case("fixed")["q"][:, 0])
