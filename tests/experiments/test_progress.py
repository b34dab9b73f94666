"""Progress: plain periodic lines when the stream is not a terminal, one tqdm bar when it is."""
import io

from urvm_mj.experiments.progress import Progress, Silent


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def _run(stream, total=1000, **kw):
    p = Progress("released", total, stream=stream, **kw)
    for k in range(1, total + 1):
        p.update(k)
    return stream.getvalue()


def test_not_a_terminal_prints_a_line_every_tenth():
    out = _run(io.StringIO()).splitlines()
    assert len(out) == 10
    assert [ln.split(":")[1].split("%")[0].strip() for ln in out] == [f"{10.0 * i:.1f}" for i in range(1, 11)]
    assert all(ln.startswith("  released: ") for ln in out)


def test_a_terminal_gets_one_bar_that_ends_at_100_percent():
    out = _run(_Terminal())
    assert "elapsed" not in out                      # not the plain lines
    frames = [f for f in out.replace("\r", "\n").splitlines() if f.strip()]
    assert frames and all(f.strip().startswith("released:") for f in frames)
    assert "100%" in frames[-1] and "1000/1000" in frames[-1]
    assert out.count("\n") == 1                      # one bar, left on its own line at the end


def test_bar_can_be_forced_either_way_and_silent_says_nothing():
    assert "elapsed" in _run(_Terminal(), bar=False)
    assert "elapsed" not in _run(io.StringIO(), bar=True)
    s = io.StringIO()
    q = Silent("x", 10)
    q.stream = s
    q.update(10)
    assert s.getvalue() == ""


def test_counts_a_resumed_run_and_advances_by_increments():
    s = io.StringIO()
    p = Progress("study", 10, stream=s, done=4, unit="sample")
    for _ in range(6):
        p.advance()
    out = s.getvalue().splitlines()
    assert [ln.split("(")[1].split(",")[0] for ln in out] == [f"{k}/10 samples" for k in range(5, 11)]
    t = _Terminal()
    q = Progress("study", 10, stream=t, done=4, unit="sample")
    q.advance(6)
    assert "10/10" in t.getvalue().replace("\r", "\n").splitlines()[-1]


def test_a_slow_run_reports_every_few_seconds_between_tenths():
    s = io.StringIO()
    p = Progress("slow", 1000, stream=s, every_s=0.0)     # every update is "a while" later
    p.update(1)
    p.update(2)
    assert len(s.getvalue().splitlines()) == 2
