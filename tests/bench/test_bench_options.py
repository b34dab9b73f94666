"""Bench options are checked by argparse, naming the option: nothing runs
with zero steps, threads, rollout cases (mujoco.rollout with zero cases crashes the process),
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
    ("control", "--experiment-seconds", "0", "a number >= 0.01"),
    ("control", "--experiment-seconds", "nan", "a number >= 0.01"),
    ("replay", "--threads", "0", "a whole number >= 1"),
    ("replay", "--duration", "0", "a number > 0"),
]


@pytest.mark.parametrize("bench, option, value, words", BAD)
def test_bad_bench_options_are_argparse_errors_naming_the_option(bench, option, value, words, capsys):
    with pytest.raises(SystemExit) as e:
        main(["bench", bench, option, value])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}: must be {words}, got" in err and value in err


def test_zero_rollout_cases_do_not_crash_the_process():
    """The command itself (in a subprocess: the crash was a segfault), and the bench function
    called directly with options that bypass argparse."""
    cmd = ["bench", "plant", "--steps", "10", "--repeats", "1", "--batch", "0"]
    p = subprocess.run([sys.executable, "-m", "urvm_mj.cli", *cmd], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2 and "argument --batch: must be a whole number >= 1, got 0" in p.stderr
    code = ("import argparse, mujoco, numpy as np\n"
            "from urvm_mj import Plant\n"
            "from urvm_mj.bench.plant_bench import _rollout\n"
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


def test_plant_bench_puts_the_dry_rollout_and_the_ratios_beside_the_full_rows():
    """The dry rows the plugin's speed is held to are in the same report: each rollout row carries
    the dry model's rollout and full/dry, and ``ratios`` repeats the rows' own numbers."""
    from urvm_mj.bench import plant_bench
    from urvm_mj.plant import backends
    report = plant_bench.run(argparse.Namespace(steps=8, repeats=1, threads=1, batch=2, closed_loop=0.0))
    rows = {(r["integrator"], r["backend"]): r for r in report["rows"]}
    if not backends.native_available()[0]:
        assert report["rollout"] == [] and "native_unavailable" in report
        return
    assert [r["integrator"] for r in report["rollout"]] == ["euler", "rk4"]
    for r in report["rollout"]:
        assert r["steps"] == 2 and r["cases"] == 2 and r["dry_steps_per_s"] > 0
        assert r["full_over_dry"] == pytest.approx(r["steps_per_s"] / r["dry_steps_per_s"], rel=1e-12)
        q = report["ratios"][r["integrator"]]
        assert q["rollout_over_dry"] == r["full_over_dry"]
        for backend in ("engine", "native"):
            assert q[f"{backend}_over_dry"] == rows[(r["integrator"], backend)]["ratio_to_dry"]
    assert report["targets"] == {"engine_over_dry_at_most": 1.25, "rollout_over_dry_at_least": 0.9}
    text = plant_bench.table(report)
    assert "full/dry" in text and "ratios rk4: " in text and "engine/dry" in text
