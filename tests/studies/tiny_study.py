"""A study of 20 ms closed loops, for the tests of options and folders (each sample ~10 ms to run)."""
import math

from urvm_mj.loop import Scenario
from urvm_mj.studies import Grid, Space, Study

POINTS = ("ok", "bad_value", "unbuildable")


def scenarios(p, seed, duration):
    if p["point"] == "bad_value":          # refused when the Scenario is made
        return {"run": Scenario(duration=duration, voltage_limit=-1.0, seed=seed)}
    if p["point"] == "unbuildable":        # valid values, a Plant that cannot take them
        return {"run": Scenario(duration=duration, initial={"eta": [0.0, 1.0]}, seed=seed)}
    return {"run": Scenario(duration=duration, estimate_scale=p["scale"], seed=seed)}


def metrics(p, out):
    e = out["run"].series["error_body"]
    return {"x_max": float(abs(e[:, 0]).max())}


def tiny(points=("ok",), scales=(1.2, 1.6, 2.0), duration=0.02, name="tiny"):
    space = Space(Grid("point", tuple(points)), Grid("scale", tuple(scales)))
    return Study(name, "20 ms runs", space, scenarios, metrics, ("x_max",), duration=duration)


def registered(monkeypatch):
    """``tiny`` among the studies the command line and ``replay`` know by name."""
    from urvm_mj.studies import run
    studies = dict(run.registry())
    studies["tiny"] = tiny()
    monkeypatch.setattr(run, "registry", lambda: studies)


def nothing_runs(monkeypatch):
    """Make any simulation of a study fail the test: what is refused must be refused before."""
    from urvm_mj.studies import engines

    def refuse(*a, **k):
        raise AssertionError("a sample ran before the refusal")
    monkeypatch.setattr(engines, "evaluate", refuse)


def is_nan(x):
    return isinstance(x, float) and math.isnan(x)
