"""``record(result, path, sink, realtime)``: an ExperimentResult as a Rerun recording."""
import sys
import time
from pathlib import Path

import numpy as np
import rerun as rr

from urvm_mj.hydro import as_current

from . import time_series as ser
from .blueprints import blueprint as default_blueprint
from .case import CaseLogger, names_from
from .scene import Scene
from .sinks import GRPC_PORT, WEB_PORT, Stream

FPS = 10.0    # a paced stream sends this many slices per simulated second (each ~100 bulk sends)


def _rows(case, i0, i1):
    T = len(case["t"])
    return {k: np.asarray(v)[i0:i1] for k, v in case.items() if np.ndim(v) > 0 and len(v) == T}


def _current_fn(info):
    """result.info["current"] as fn(t), when it is something ``as_current`` takes (a vector, a
    Current, a function); a description string (repr) gives no arrow."""
    cur = (info or {}).get("current")
    if cur is None or isinstance(cur, str):
        return None
    try:
        return as_current(cur)
    except (TypeError, ValueError):
        return None


def world_coordinates(rec):
    """Our world frame is NED-like: x forward (north), y right (east), z down: Rerun's FRD
    (right-handed, z down), so the viewer's "up" is world -z."""
    rec.log("world", rr.ViewCoordinates.FRD, static=True)


def case_loggers(result):
    """{case: CaseLogger} for a result, the series entity paths they will write, component names."""
    scene = Scene(result.model) if result.model is not None else None
    names = names_from(scene, result.info)
    current = _current_fn(result.info)
    cases = list(result.cases)
    multi = len(cases) > 1
    # with several cases the ideal one is the pilot's intent: drawn as a path, not a robot; of the
    # robots, the last case (released < controlled, aba < newton-euler) is solid, the others ghosts
    ideal = {c: multi and c == result.ideal_case for c in cases}
    robots = [c for c in cases if not ideal[c] and scene is not None and "qpos" in result.cases[c]
              and scene.qpos_for(np.asarray(result.cases[c]["qpos"])[:1]) is not None]
    loggers = {c: CaseLogger(c, scene, names=names, color_offset=3 * i, current=current, ideal=ideal[c],
                             ghost=c in robots[:-1]) for i, c in enumerate(cases)}
    planned = [p for c in cases for p in loggers[c].series.planned(ser.series_of(result.cases[c]))]
    return loggers, planned, names


def record(result, path, sink="save", realtime=False, *, blueprint=None, serve_wait=None, fps=FPS,
           grpc_port=GRPC_PORT, web_port=WEB_PORT):
    """Write ``result`` (an ExperimentResult) as a Rerun recording at ``path``; returns the path.

    sink: "save" (file only), "spawn" (file + a local viewer; without a display: file only, with a
    message), "serve" (file + gRPC and web viewer in this process; the URL is printed and the
    server stays up ``serve_wait`` s, None = until Ctrl-C). realtime: pace a live stream (spawn,
    serve) to simulated time; a file is always written in one go. blueprint: a rerun Blueprint
    replacing the experiment's default layout. grpc_port, web_port: where "spawn" / "serve" listen.
    """
    loggers, planned, names = case_loggers(result)
    cases = list(result.cases)
    if blueprint is None:
        replayable = result.model is not None and any("qpos" in result.cases[c] for c in cases)
        blueprint = default_blueprint(result.name, cases, planned, has_scene=replayable,
                                      ideal=result.ideal_case,
                                      names=names, info=result.info)
    stream = Stream(path, sink, name=result.name, blueprint=blueprint, serve_wait=serve_wait,
                    grpc_port=grpc_port, web_port=web_port)
    rec = stream.rec
    try:
        world_coordinates(rec)
        timed = []
        for c in cases:
            case = result.cases[c]
            if ser.index_of(case["t"]) is None:            # a sweep, not a time series
                axis, values = ser.sweep_axis(case)
                loggers[c].log(rec, case, timeline=axis, times=values, kind="sequence")
            else:
                timed.append(c)
        ideal = result.ideal_case
        if ideal in result.cases and "ee" in result.cases[ideal]:
            loggers[ideal].log_ideal_path(rec, result.cases[ideal]["ee"])
        if realtime and stream.live:
            _paced(stream, result, timed, loggers, fps)
        else:
            if realtime and sink == "save":
                print("urvm-mj viz: --realtime paces a live viewer (--rerun spawn|serve); the .rrd is "
                      "written at once", file=sys.stderr)
            for c in timed:
                loggers[c].log(rec, result.cases[c])
    finally:
        stream.close()
    return Path(path)


def _paced(stream, result, cases, loggers, fps):
    """Send the run in slices of 1/fps simulated seconds, each when the wall clock reaches it (if
    the viewer goes away meanwhile, the rest goes to the file at once)."""
    if not cases:
        return
    rec = stream.rec
    t_end = max(float(result.cases[c]["t"][-1]) for c in cases)
    done = {c: 0 for c in cases}
    start = time.perf_counter()
    for k in range(int(np.ceil(t_end * fps)) + 1):
        te = min(k / fps, t_end)
        for c in cases:
            t = result.cases[c]["t"]
            i1 = int(np.searchsorted(t, te, side="right"))
            if i1 > done[c]:
                loggers[c].log(rec, _rows(result.cases[c], done[c], i1))
                done[c] = i1
        if stream.live:
            stream.flush()
        lag = start + te - time.perf_counter()
        if lag > 0 and stream.live:
            time.sleep(lag)
