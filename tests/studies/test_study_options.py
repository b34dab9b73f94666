"""Every option of ``run_study`` / ``urvm-mj study run`` checked before anything is claimed on disk or
run: bad values, a duration shorter than a plant step, a Ray address where nothing answers."""
import socket
import threading
import time

import pytest
from tiny_study import nothing_runs, tiny

from urvm_mj.cli import main
from urvm_mj.studies import StudyError, read_table, run_study
from urvm_mj.studies.engines import ray_address, reach_ray


@pytest.mark.parametrize("kw, words", [
    (dict(chunk=0), "--chunk must be a whole number >= 1, got 0"),
    (dict(chunk=-1), "--chunk must be a whole number >= 1, got -1"),
    (dict(chunk=True), "--chunk must be a whole number >= 1, got True"),
    (dict(chunk=2.0), "--chunk must be a whole number >= 1, got 2.0"),
    (dict(workers=True), "--workers must be a whole number >= 1"),
    (dict(duration=1e-9), "--duration 1e-09: Scenario.duration = 1e-09 s is less than one plant step"),
    (dict(duration=float("nan")), "--duration must be a positive number"),
    (dict(resume="yes"), "run_study: resume must be True or False, got str 'yes'"),
    (dict(overwrite=1), "run_study: overwrite must be True or False, got int 1"),
    (dict(progress=None), "run_study: progress must be True or False"),
    (dict(ray=5), "--ray must be a HOST:PORT address or 'auto', got int 5"),
    (dict(ray="localhost"), "--ray localhost: need HOST:PORT"),
    (dict(ray="host:0"), "--ray host:0: need HOST:PORT"),
    (dict(ray="host:port"), "--ray host:port: need HOST:PORT"),
    (dict(ray="127.0.0.1:1"), "--ray 127.0.0.1:1: cannot start or reach Ray"),
])
def test_a_bad_option_is_refused_before_anything_is_claimed_or_run(tmp_path, monkeypatch, kw, words):
    nothing_runs(monkeypatch)
    with pytest.raises(StudyError) as e:
        run_study(tiny(), tmp_path / "out", **{"progress": False, **kw})
    assert words in str(e.value)
    assert not (tmp_path / "out").exists()


def test_out_must_be_a_path(monkeypatch):
    nothing_runs(monkeypatch)
    with pytest.raises(StudyError, match="--out must be a folder path, got NoneType"):
        run_study(tiny(), None, progress=False)


def test_a_duration_of_at_least_one_step_runs(tmp_path):
    folder, summ = run_study(tiny(scales=(1.6,)), tmp_path, duration=0.001, progress=False)
    assert summ["status"] == {"ok": 1}


@pytest.mark.parametrize("chunk", [1, 2, 5])
def test_every_chunk_size_gives_every_sample_once(tmp_path, chunk):
    folder, _ = run_study(tiny(), tmp_path, chunk=chunk, workers=2, progress=False)
    assert read_table(folder).column("index").to_pylist() == [0, 1, 2]
    assert len(list((folder / "results.parquet").glob("part-*"))) == -(-3 // chunk)


def test_the_cli_refuses_chunk_zero_and_a_sub_step_duration_with_exit_2(tmp_path, capsys):
    for opt, words in ((["--chunk", "0"], "--chunk must be a whole number >= 1, got 0"),
                       (["--duration", "1e-9"], "less than one plant step (0.001 s)")):
        argv = ["study", "run", "feedforward", "--out", str(tmp_path), "--samples", "2", "--quiet", *opt]
        assert main(argv) == 2
        assert words in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_ray_address_where_nothing_listens_is_refused_fast_and_nothing_is_claimed(tmp_path, capsys):
    t0 = time.monotonic()
    argv = ["study", "run", "feedforward", "--out", str(tmp_path / "ray3"), "--samples", "2", "--duration",
            "0.05", "--quiet", "--workers", "1", "--ray", "127.0.0.1:1"]
    assert main(argv) == 2
    assert "--ray 127.0.0.1:1: cannot start or reach Ray" in capsys.readouterr().err
    assert time.monotonic() - t0 < 60           # ray.init alone retried it for ever
    assert not (tmp_path / "ray3").exists()


def test_a_ray_address_that_never_answers_is_refused_within_the_timeout():
    t0 = time.monotonic()
    with pytest.raises(StudyError, match=r"--ray 192\.0\.2\.1:6379: cannot start or reach Ray"):
        reach_ray("192.0.2.1:6379", timeout=0.5)     # TEST-NET-1: routed nowhere (RFC 5737)
    assert time.monotonic() - t0 < 30


def test_an_address_that_is_not_a_ray_head_is_refused_within_the_timeout():
    # a listener that accepts and never answers (ray.init would wait for its GCS for ever), then one that
    # answers something else than gRPC
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen(4)
        port = srv.getsockname()[1]
        t0 = time.monotonic()
        at = f"127.0.0.1:{port}"
        with pytest.raises(StudyError, match=rf"--ray {at}: cannot start or reach Ray \(something answers at "
                                             rf"{at}, but no gRPC server"):
            reach_ray(f"127.0.0.1:{port}", timeout=0.5)
        assert time.monotonic() - t0 < 30

        def http_reply():
            c, _ = srv.accept()
            with c:
                c.recv(64)
                c.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")
        answer = threading.Thread(target=http_reply)
        answer.start()
        with pytest.raises(StudyError, match="but no gRPC server"):
            reach_ray(f"127.0.0.1:{port}", timeout=5)
        answer.join()


def test_ray_addresses_are_parsed():
    assert ray_address("auto") is None
    assert ray_address("10.0.0.5:6379") == ("10.0.0.5", 6379)
    assert ray_address("ray://head.local:10001") == ("head.local", 10001)
    assert ray_address("[::1]:6379") == ("::1", 6379)
