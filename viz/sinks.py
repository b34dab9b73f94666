"""Where a recording goes: ``save`` (an .rrd file), ``spawn`` (also a local native viewer),
``serve`` (also a gRPC server + web viewer in this process, URL printed). Every sink writes the
.rrd: a viewer that cannot be reached never costs the data.

Without a display (no DISPLAY / WAYLAND_DISPLAY on Linux, or a DISPLAY no X server answers on)
``spawn`` does not try: a viewer started there cannot open a window, and rerun-sdk then drops the
data and blocks in its flush. Likewise ``serve`` does not start on a port that is taken, and a
viewer that vanishes mid-run costs at most ``FLUSH_TIMEOUT`` s at ``close()``. Each time we say
which sink failed and what to do, keep the .rrd, and return normally.
"""
import os
import re
import shutil
import socket
import sys
import time
from pathlib import Path

import rerun as rr

SINKS = ("save", "spawn", "serve")
GRPC_PORT = 9876
WEB_PORT = 9090
FLUSH_TIMEOUT = 30.0   # s: bounds close() when a live viewer stops answering (rerun would wait forever)


def display_available(env=None, platform=None):
    """Whether a native viewer could open a window here."""
    env = os.environ if env is None else env
    platform = sys.platform if platform is None else platform
    if platform in ("darwin", "win32"):
        return True
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def x_server_answers(display, timeout=1.0):
    """Whether an X server accepts connections at ``display`` (``[host]:N[.S]``). A stale DISPLAY
    (a forwarded session gone, ``:99`` with no Xvfb) would make the spawned viewer exit at once,
    after rerun-sdk has waited for it; a display we cannot parse is given the benefit of the doubt."""
    m = re.fullmatch(r"(?P<host>[^:/]*):(?P<n>\d+)(?:\.\d+)?", display or "")
    if m is None:
        return True
    n, host = int(m["n"]), m["host"]
    if host in ("", "unix"):
        if not hasattr(socket, "AF_UNIX"):
            return True
        path = f"/tmp/.X11-unix/X{n}"
        paths = [path] + (["\0" + path] if sys.platform == "linux" else [])
        for path in paths:   # the socket file, then Linux's abstract socket of the same name
            try:
                with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
                    s.settimeout(timeout)
                    s.connect(path)
                return True
            except OSError:
                pass
        if host == "unix":
            return False
        host = "localhost"
    return _connects(host, 6000 + n, timeout)


def _connects(host, port, timeout=1.0):
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


def port_free(port, host="0.0.0.0"):
    """Whether a server could listen on ``port`` (rerun's gRPC server binds 0.0.0.0)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # as servers do: TIME_WAIT is no conflict
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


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
            raise ValueError(f"rerun sink must be one of {', '.join(SINKS)} (or 'none' in the CLI), "
                             f"got {sink!r}")
        self.path = os.fspath(path)
        self.shown = shown_path(self.path)
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        self.requested = sink
        self.sink = sink
        self.serve_wait = serve_wait
        self.url = None
        self._live_failed = False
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
        display = os.environ.get("DISPLAY")
        if sys.platform not in ("darwin", "win32") and not os.environ.get("WAYLAND_DISPLAY") \
                and not x_server_answers(display):
            self._fallback(f"no X server answers on DISPLAY={display} (a stale DISPLAY: the session that set "
                           "it is gone, or Xvfb is not running): the 'spawn' sink starts no Rerun viewer",
                           "unset DISPLAY or point it at a running X server, or use `--rerun serve`")
            return []
        try:
            rr.spawn(port=port, connect=False, recording=self.rec, executable_path=viewer_executable())
        except Exception as e:  # no `rerun` executable, port taken, ...
            self._fallback(f"could not spawn a Rerun viewer ({e})",
                           "the viewer comes with pip install rerun-sdk")
            return []
        if not _connects("127.0.0.1", port):    # the viewer exited (no window) or listens elsewhere
            self._fallback(f"the 'spawn' sink: the Rerun viewer is not listening on port {port} (it could "
                           "not open a window, or failed to start)", "check that `rerun` opens a window here")
            return []
        return [rr.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy")]

    def _fallback(self, why, todo):
        """A live sink that cannot work: say why and what to do, and keep writing the file."""
        _say(f"{why}. The recording is still written to {self.shown}: open it with `rerun {self.shown}` "
             f"({todo}).")
        self.sink = "save"

    def _serve(self, port, web_port):
        self.url = f"rerun+http://127.0.0.1:{port}/proxy"
        if not port_free(port):
            self._fallback(f"the 'serve' sink cannot listen: port {port} is in use (another Rerun viewer "
                           "or server?)",
                           "stop the other server or pass a free grpc_port")
            return []
        sink = rr.GrpcServerSink(port=port)
        try:
            rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=self.url)
            _say(f"serving the recording: open http://localhost:{web_port}/?url={self.url} in a browser, "
                 f"or run `rerun {self.url}`")
        except Exception as e:
            _say(f"no web viewer ({e}); connect a native viewer with `rerun {self.url}`")
        return [sink]

    def flush(self, timeout=None):
        """Flush, waiting at most ``timeout`` s (default FLUSH_TIMEOUT). A live sink that fails
        (the viewer was closed, never answered) is reported once and the stream goes on as a file
        (``live`` becomes False); a failing file sink raises."""
        try:
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT if timeout is None else timeout)
        except Exception as e:  # rerun raises RuntimeError ("gRPC has been unable to connect ...")
            if self._live_failed:
                return          # the dead live sink is still attached: already said
            if self.sink == "save":
                raise
            self._live_failed = True
            target = self.url or "the spawned viewer"
            self._fallback(f"the Rerun '{self.requested}' sink ({target}) failed: {e}",
                           "the live view is incomplete; the file is not")

    def close(self, flush_timeout=None):
        """Flush (bounded by ``flush_timeout``, default FLUSH_TIMEOUT s), serve if asked, disconnect.
        A live sink that fails here is reported, not raised: the file sink is complete regardless."""
        self.flush(flush_timeout)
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
