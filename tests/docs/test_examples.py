"""Examples cannot go stale: every runnable block of README.md and docs/ (see docs_runnable.py) and every
script in examples/ runs here, in a fresh interpreter in a temporary folder, so an example that
breaks fails the tests. The README stays a front page (<= 12 KB) with the quick-start commands."""
import os
import re
import subprocess
import sys

import pytest
from docs_runnable import CHECKOUT, MARKER, all_blocks, blocks, pages

EXAMPLES = sorted((CHECKOUT / "examples").glob("*.py"))
SHORT = "0.2"     # simulated seconds for each example script (its --duration)


def _run(args, cwd, timeout=300):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def _check(r, what):
    assert r.returncode == 0, (f"{what} failed (exit code {r.returncode}):\n"
                               f"{r.stdout[-2000:]}\n{r.stderr[-4000:]}")


@pytest.mark.parametrize("block", all_blocks(), ids=lambda b: b.id)
def test_runnable_block(block, tmp_path):
    _check(_run(["-c", block.code], tmp_path), block.id)


def test_the_readme_runs_a_plant_and_a_controller():
    code = [b.code for b in blocks(CHECKOUT / "README.md")]
    assert any("Plant(" in c and "set_current" in c for c in code)
    assert any("StationKeeper(" in c for c in code)


def test_every_page_is_collected_and_a_stray_marker_is_an_error(tmp_path):
    assert CHECKOUT / "README.md" in pages() and CHECKOUT / "docs" / "plant.md" in pages()
    bad = tmp_path / "bad.md"
    bad.write_text(f"text\n{MARKER}\n\n```bash\necho no\n```\n")
    with pytest.raises(ValueError, match=r"bad\.md:2: .* must be followed by a ```python block"):
        blocks(bad)
    good = tmp_path / "good.md"
    good.write_text(f"{MARKER}\n```python\nx = 1\n```\n\n```python\nnot collected\n```\n")
    assert [(b.line, b.code) for b in blocks(good)] == [(3, "x = 1\n")]


def test_examples_folder_holds_the_promised_scripts():
    assert {p.name for p in EXAMPLES} >= {"own_vehicle_from_mjcf.py", "custom_current.py",
                                          "gym_random_policy.py", "study.py"}


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_script(script, tmp_path):
    _check(_run([str(script), "--duration", SHORT], tmp_path), script.name)


def test_readme_is_a_front_page_with_the_ci_commands():
    readme = (CHECKOUT / "README.md").read_text(encoding="utf-8")
    assert len(readme.encode("utf-8")) <= 12 * 1024
    ci = (CHECKOUT / ".ci" / "run").read_text(encoding="utf-8")
    test_cmd = re.search(r"^(pip install \"\.\[test\]\" && pytest)$", ci, re.M).group(1)
    assert test_cmd in readme
    assert 'pip install ".[plot]" && urvm-mj experiment station-keeping --out runs' in readme
