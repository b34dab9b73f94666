"""Fuzz: the options of ``urvm-mj study run``. Any argv either runs (exit 0, a complete folder: study.json,
metrics.json and one row per sample) or is refused with exit 2 and a message naming the option (argparse's
usage error, or ``urvm-mj study: ...``), never a traceback, and a refused run claims nothing on disk
(docs/studies.md)."""
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import event, given
from hypothesis import strategies as st

from urvm_mj.cli import main
from urvm_mj.studies import read_table

pytestmark = pytest.mark.fuzz

# (valid, invalid) values; every valid run is short: 1-2 samples of runs of at most 10 ms
OPTIONS = {
    "name": (("feedforward", "robustness"), ("nope", "", "Coupling")),
    "--samples": (("1", "2"), ("0", "-1", "abc", "1e3", "", "2.0")),
    "--duration": (("0.005", "0.01", "0.001"), ("0", "1e-9", "0.0004", "nan", "inf", "-1", "x", "")),
    "--seed": (("0", "5", "9223372036854775807"), ("-1", "9223372036854775808", "x", "1.5")),
    "--workers": (("1", "2"), ("0", "-2", "x", "2.0")),
    "--chunk": (("1", "2", "7"), ("0", "-1", "x", "1.0")),
    "--ray": ((), ("127.0.0.1:1", "nohost", "host:0", "ray://", ":6379")),
}
if os.environ.get("HYPOTHESIS_PROFILE") == "sanitize":      # Ray's own C++ libraries are not what
    OPTIONS["--ray"] = ((), ("nohost", "host:0", "ray://", ":6379"))   # .ci/sanitize checks: not loaded
# the words a refusal of each option must contain (argparse: "argument --chunk: invalid int value")
NAMES = {"name": ("unknown study",), "--samples": ("--samples",), "--duration": ("--duration", "duration"),
         "--seed": ("--seed",), "--workers": ("--workers",), "--chunk": ("--chunk",), "--ray": ("--ray",)}


@st.composite
def argvs(draw):
    """(argv, the options given an invalid value): about a third of the examples all valid."""
    some = st.lists(st.sampled_from(sorted(OPTIONS)), min_size=1, max_size=2, unique=True)
    wrong = draw(st.one_of(st.just(()), some, some))
    # --samples and --duration always (else a shipped study's 25-1000 samples of 10 s)
    given_ = ["name", "--samples", "--duration"] + draw(st.lists(st.sampled_from(("--seed", "--workers",
                                                                                   "--chunk")),
                                                                 unique=True, max_size=3))
    given_ += [o for o in wrong if o not in given_]

    def value(opt):
        valid, invalid = OPTIONS[opt]
        return draw(st.sampled_from(invalid if opt in wrong else valid))
    argv = ["study", "run", value("name"), "--out", "{out}"]
    for opt in given_[1:]:
        argv += [opt, value(opt)]
    flags = draw(st.lists(st.sampled_from(("--resume", "--overwrite", "--quiet")), unique=True, max_size=2))
    return argv + flags, tuple(wrong)


@pytest.fixture
def no_figures(monkeypatch):
    """The figures are not what is fuzzed, and take most of a short run's time."""
    monkeypatch.setattr("urvm_mj.studies.run._pyplot", lambda: None)


@given(case=argvs())
def test_any_study_run_options_run_or_are_refused_naming_the_option(case, capsys, no_figures):
    argv, wrong = case
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        args = [a.replace("{out}", str(out)) for a in argv]
        capsys.readouterr()
        try:
            code = main(args)
        except SystemExit as e:     # argparse: a usage error
            code = e.code
        err = capsys.readouterr().err
        event(f"exit {code}")
        assert "Traceback" not in err, err
        assert code in (0, 2), (code, err)
        both = "--resume" in args and "--overwrite" in args
        if code == 2:
            assert wrong or both, f"a valid command was refused: {err}"
            assert "urvm-mj study: " in err or "error:" in err, err
            words = [w for o in wrong for w in NAMES[o]] + (["exclude each other"] if both else [])
            assert any(w in err for w in words), f"{err!r} names none of {wrong}"
            assert not out.exists(), f"a refused run left {sorted(p.name for p in out.rglob('*'))}"
            return
        assert not wrong and not both, f"accepted {wrong or 'both --resume and --overwrite'}: {args}"
        folder = out / args[2]
        assert (folder / "study.json").is_file() and (folder / "metrics.json").is_file()
        n = int(args[args.index("--samples") + 1])
        assert read_table(folder).column("index").to_pylist() == list(range(n))
