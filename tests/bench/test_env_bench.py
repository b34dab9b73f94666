"""The env rows of ``urvm-mj bench control`` (urvm_mj/bench/env_bench.py): every row measured, ratios
to the plant alone of the same run, the table printable."""
import types

from native_build import require_native

from urvm_mj.bench import env_bench as bench_env


def test_env_rows_and_table():
    require_native()
    r = bench_env.env_rows(types.SimpleNamespace(env_steps=50, repeats=1))
    single = r["single"]
    assert set(single) == {"plant alone (per 10 steps)", "station_keeping", "station_keeping (python loop)",
                           "station_keeping_wrench", "station_keeping_wrench (python loop)"}
    plant = r["plant_alone_steps_s"]
    for row in single.values():
        assert row["steps_s"] > 0 and abs(row["over_plant"] - row["steps_s"] / plant) < 1e-12
    # the compiled path is faster than the Python loop it replaces (~0.3 ms vs 9 ms per step for the wrench)
    fast, slow = single["station_keeping_wrench"], single["station_keeping_wrench (python loop)"]
    assert fast["steps_s"] > 3 * slow["steps_s"]
    b = r["batch"]
    assert b["copies"] == 8 and b["threads_1_env_steps_s"] > 0 and b["threads_2_env_steps_s"] > 0
    assert abs(b["two_over_one"] - b["threads_2_env_steps_s"] / b["threads_1_env_steps_s"]) < 1e-9
    text = "\n".join(bench_env.table_rows(r))
    assert "station_keeping_wrench" in text and "2/1 =" in text and "target >= 1.8" in text
