"""docs/gen/generate.py on a tiny fixture: the pages hold the numbers of the files given, and name
the commit, machine and date; hand-written prose outside the generated block survives."""
import json
import os
import re
import subprocess
import sys

import pytest
from docs_runnable import CHECKOUT

SCRIPT = CHECKOUT / "docs" / "gen" / "generate.py"
BEGIN = "<!-- generated: begin (python docs/gen/generate.py; do not edit by hand) -->"
END = "<!-- generated: end -->"
PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 16     # content is not looked at: copied as it is


def _generate(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=CHECKOUT)


@pytest.fixture
def fixture(tmp_path):
    docs, runs, bench = tmp_path / "docs", tmp_path / "runs", tmp_path / "bench"
    (docs / "experiments").mkdir(parents=True)
    page = docs / "experiments" / "station-keeping.md"
    page.write_text(f"# station-keeping\n\nHand-written prose.\n\n{BEGIN}\nold\n{END}\n\nMore prose.\n")
    sk = runs / "station-keeping"
    sk.mkdir(parents=True)
    (sk / "metrics.json").write_text(json.dumps({"max_abs_error_x_controlled": 0.000110123, "model": "aba",
                                                 "reaching_time_x_s": None, "thrusts_N": [1.0, 2.5],
                                                 "steps": 12345, "trial": "_alt_1|b"}))
    (sk / "fig6_13_vehicle_error.png").write_bytes(PNG)   # a key figure of station-keeping
    (sk / "fig6_16_joints.png").write_bytes(PNG)          # not a key figure
    (runs / "my-study").mkdir()
    (runs / "my-study" / "metrics.json").write_text(json.dumps({"score": 0.5}))
    bench.mkdir()
    (bench / "bench-plant.json").write_text(json.dumps({
        "timestep_s": 0.001,
        "rows": [{"integrator": "rk4", "backend": "native", "us_per_step": 16.3282, "steps_per_s": 61243.7}],
    }))
    (bench / "c.json").write_text(json.dumps({"latency": {"native C": {"median_us": 1.9795, "p99_us": 7.9}},
                                              "clock": "wall"}))
    return tmp_path, docs, runs, bench, page


def test_pages_hold_the_numbers_and_where_they_come_from(fixture):
    tmp, docs, runs, bench, page = fixture
    r = _generate("--runs", runs, "--bench", bench / "bench-plant.json",
                  "--bench", f"control={bench / 'c.json'}", "--docs", docs)
    assert r.returncode == 0, r.stderr
    results = (docs / "results.md").read_text()
    assert "| max_abs_error_x_controlled | 0.0001101 |" in results
    assert "| model | aba |" in results and "| reaching_time_x_s | None |" in results
    assert "| thrusts_N | [1, 2.5] |" in results and "| steps | 12 345 |" in results
    assert "| trial | \\_alt_1\\|b |" in results       # text: no emphasis, no cell split
    assert "## station-keeping ([page](experiments/station-keeping.md))" in results
    assert "## my-study\n" in results and "| score | 0.5 |" in results          # no page: no link
    assert results.index("## station-keeping") < results.index("## my-study")   # thesis order first
    perf = (docs / "performance.md").read_text()
    assert "## plant" in perf and "## control" in perf
    assert "| integrator | backend | us_per_step | steps_per_s |" in perf
    assert "| rk4 | native | 16.33 | 61 244 |" in perf
    assert "| native C | 1.98 | 7.9 |" in perf and "| clock | wall |" in perf
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=CHECKOUT, capture_output=True, text=True)
    for text in (results, perf, page.read_text()):
        if head.returncode == 0:
            assert f"| commit | `{head.stdout.strip()}" in text
        assert re.search(rf"\| machine \| .*, {os.cpu_count()} CPUs, ", text)
        assert re.search(r"\| measured \| \d{4}-\d\d-\d\d \d\d:\d\d", text)
        assert re.search(r"\| generated \| \d{4}-\d\d-\d\d \d\d:\d\d UTC", text)


def test_experiment_page_block_is_replaced_prose_kept_key_figures_copied(fixture):
    tmp, docs, runs, bench, page = fixture
    for _ in range(2):                                   # regenerating replaces, never appends
        r = _generate("--runs", runs, "--docs", docs)
        assert r.returncode == 0, r.stderr
    text = page.read_text()
    assert text.startswith("# station-keeping\n\nHand-written prose.\n\n" + BEGIN)
    assert text.rstrip().endswith(END + "\n\nMore prose.")
    assert text.count(BEGIN) == 1 and "\nold\n" not in text
    assert "![fig6_13_vehicle_error.png](img/station-keeping/fig6_13_vehicle_error.png)" in text
    assert "| max_abs_error_x_controlled | 0.0001101 |" in text
    img = docs / "experiments" / "img" / "station-keeping"
    assert sorted(p.name for p in img.iterdir()) == ["fig6_13_vehicle_error.png"]
    assert not (docs / "performance.md").exists()        # no --bench: the page is not touched
    r = _generate("--runs", runs, "--docs", docs, "--figures", "all")
    assert sorted(p.name for p in img.iterdir()) == ["fig6_13_vehicle_error.png", "fig6_16_joints.png"]


def test_bad_input_is_named(fixture):
    tmp, docs, runs, bench, page = fixture
    r = _generate("--bench", tmp / "missing.json", "--docs", docs)
    assert r.returncode != 0 and "missing.json" in r.stderr
    page.write_text("# no block\n")
    r = _generate("--runs", runs, "--docs", docs)
    assert r.returncode != 0 and "station-keeping.md has no generated block" in r.stderr
    r = _generate("--runs", tmp / "empty", "--docs", docs)
    assert r.returncode != 0 and "no NAME/metrics.json under" in r.stderr
    r = _generate("--docs", docs)
    assert r.returncode != 0 and "nothing to do" in r.stderr
