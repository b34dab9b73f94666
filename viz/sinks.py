"""Where a recording goes: ``save`` (an .rrd file), ``spawn`` (also a local native viewer),
``serve`` (also a gRPC server + web viewer in this process, URL printed). Every sink writes the
.rrd: a viewer that cannot be reached never costs the data.

Without a display (no DISPLAY / WAYLAND_DISPLAY on Linux) ``spawn`` does not try: a viewer
started there cannot open a window, and rerun-sdk then drops the data and hangs for seconds at
exit. We say so, keep the .rrd, and return normally.
"""
import os
import shutil
import sys
import time
from pathlib import Path

import rerun as rr

SINKS = ("save", "spawn", "serve")
GRPC_PORT = 9876
WEB_PORT = 9090


def display_available(env=None, platform=None):
    """Whether a native viewer could open a window here."""
    env = os.environ if env is None else env
    platform = sys.platform if platform is None else platform
    if platform in ("darwin", "win32"):
        return True
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def viewer_executable():
    """The ``rerun`` viewer: on PATH, else next to this Python (a venv used without activating it)."""
    found = shutil.which("rerun")
    if found:
        return found
    sibling = Path(sys.executable).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
    return str(sibling) if sibling.exists() else None


def shown_path(path):
    """The path to tell the user. The experiment runner writes into a staging folder
    ``DIR/.NAME.partial/`` that it renames to ``DIR/NAME/`` when the run is complete, so a message
    naming the staging path would point at nothing: name the final one."""
    p = Path(path)
    stage = p.parent.name
    if stage.startswith(".") and stage.endswith(".partial") and len(stage) > len("..partial"):
        return str(p.parent.parent / stage[1:-len(".partial")] / p.name)
    return str(p)


def _say(msg):
    print(f"urvm-mj viz: {msg}", file=sys.stderr, flush=True)


class Stream:
    """A RecordingStream with its sinks; ``close()`` flushes, writes the file and (for serve)
    keeps the server up for ``serve_wait`` seconds (None: until Ctrl-C)."""

    def __init__(self, path, sink="save", *, application_id="urvm-mj", name=None, blueprint=None,
                 serve_wait=None, grpc_port=GRPC_PORT, web_port=WEB_PORT, recording_id=None):
        if sink not in SINKS:
            raise ValueError(f"rerun sink must be one of {', '.join(SINKS)} (or 'none' in the CLI), got {sink!r}")
        self.path = os.fspath(path)
        self.shown = shown_path(self.path)
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        self.requested = sink
        self.sink = sink
        self.serve_wait = serve_wait
        self.url = None
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        if name:
            self.rec.send_recording_name(name)
        sinks = [rr.FileSink(self.path)]
        if sink == "spawn":
            sinks += self._spawn(grpc_port)
        elif sink == "serve":
            sinks += self._serve(grpc_port, web_port)
        self.rec.set_sinks(*sinks)
        if blueprint is not None:
            self.rec.send_blueprint(blueprint, make_active=True, make_default=True)

    @property
    def live(self):
        """Whether someone may be watching while we log (pacing to real time makes sense)."""
        return self.sink in ("spawn", "serve")

    def _spawn(self, port):
        if not display_available():
            _say("no display (DISPLAY / WAYLAND_DISPLAY unset): not spawning a Rerun viewer. "
                 f"The recording is still written to {self.shown}; open it later with `rerun {self.shown}` "
                 "on a machine with a display, or use `--rerun serve` to watch it in a browser.")
            self.sink = "save"
            return []
        try:
            rr.spawn(port=port, connect=False, recording=self.rec, executable_path=viewer_executable())
        except Exception as e:  # no `rerun` executable, port taken, ...
            _say(f"could not spawn a Rerun viewer ({e}); the recording is still written to {self.shown} "
                 f"(open it with `rerun {self.shown}`).")
            self.sink = "save"
            return []
        return [rr.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy")]

    def _serve(self, port, web_port):
        self.url = f"rerun+http://127.0.0.1:{port}/proxy"
        sink = rr.GrpcServerSink(port=port)
        try:
            rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=self.url)
            _say(f"serving the recording: open http://localhost:{web_port}/?url={self.url} in a browser, "
                 f"or run `rerun {self.url}`")
        except Exception as e:
            _say(f"no web viewer ({e}); connect a native viewer with `rerun {self.url}`")
        return [sink]

    def close(self):
        self.rec.flush()
        if self.sink == "serve":
            wait = self.serve_wait
            _say(f"recording complete ({self.shown}); serving it at {self.url} "
                 + ("until Ctrl-C" if wait is None else f"for {wait:g} s"))
            try:
                if wait is None:
                    while True:
                        time.sleep(3600)
                else:
                    time.sleep(wait)
            except KeyboardInterrupt:
                pass
        self.rec.disconnect()
