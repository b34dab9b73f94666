"""Bench options are checked by argparse, naming the option (D3 and the low items): nothing runs
with zero steps, threads, rollout cases (D3: mujoco.rollout with zero cases crashes the process),
repeats or calls, a negative closed-loop time or a zero decimation."""
import argparse
import subprocess
import sys

import pytest

from urvm_mj.cli import main

BAD = [
    ("plant", "--steps", "0", "a whole number >= 1"),
    ("plant", "--steps", "-5", "a whole number >= 1"),
    ("plant", "--threads", "0", "a whole number >= 1"),
    ("plant", "--batch", "-1", "a whole number >= 1"),
    ("plant", "--batch", "0", "a whole number >= 1"),
    ("plant", "--repeats", "0", "a whole number >= 1"),
    ("plant", "--steps", "2.5", "a whole number >= 1"),
    ("plant", "--closed-loop", "-1", "a number >= 0"),
    ("plant", "--closed-loop", "nan", "a number >= 0"),
    ("aba", "--calls", "0", "a whole number >= 1"),
    ("aba", "--calls", "-1", "a whole number >= 1"),
    ("aba", "--repeats", "0", "a whole number >= 1"),
    ("viz", "--decimation", "0", "a whole number >= 1"),
    ("viz", "--duration", "0", "a number > 0"),
    ("viz", "--live-steps", "0", "a whole number >= 1"),
    ("viz", "--repeats", "0", "a whole number >= 1"),
]


@pytest.mark.parametrize("bench, option, value, words", BAD)
def test_D3_bad_bench_options_are_argparse_errors_naming_the_option(bench, option, value, words, capsys):
    with pytest.raises(SystemExit) as e:
        main(["bench", bench, option, value])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}: must be {words}, got" in err and value in err


def test_D3_zero_rollout_cases_do_not_crash_the_process():
    """The command itself (in a subprocess: the crash was a segfault), and the bench function
    called directly with options that bypass argparse."""
    cmd = ["bench", "plant", "--steps", "10", "--repeats", "1", "--batch", "0"]
    p = subprocess.run([sys.executable, "-m", "urvm_mj.cli", *cmd], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2 and "argument --batch: must be a whole number >= 1, got 0" in p.stderr
    code = ("import argparse, mujoco, numpy as np\n"
            "from urvm_mj import Plant\n"
            "from urvm_mj.bench.plant import _rollout\n"
            "p = Plant()\n"
            "args = argparse.Namespace(batch=0, threads=1, steps=8, repeats=1)\n"
            "_rollout(p.model, np.zeros(p.model.nu), args)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 1, (p.returncode, p.stderr)
    assert "rollout needs --batch >= 1 and --threads >= 1, got 0 and 1" in p.stderr


def test_good_values_still_parse():
    from urvm_mj.bench import number
    assert number()("3") == 3 and number(float, 0)("0") == 0.0 and number(float, 0, above=True)("0.5") == 0.5
    with pytest.raises(argparse.ArgumentTypeError):
        number(float, 0, above=True)("0")
