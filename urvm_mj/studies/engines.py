"""Where a study's samples run: ``local`` (this process, ``loop.run_many`` on threads: the compiled
loop releases the GIL) or ``ray`` (tasks on a Ray cluster, each a chunk of samples run on one
thread). Both hand each finished chunk's rows to ``on_rows`` as it comes back; a row depends only on
its sample, so the table is the same bits whatever the engine, the workers and the chunking.

Ray (optional: ``pip install 'urvm-mj[ray]'``): ``address="auto"`` starts a local Ray for this run
(stopped at the end), any other address joins that cluster (``ray start --head`` on a machine, then
``--ray HOST:PORT``). A task whose worker process dies is run again by Ray (``max_retries``), and
since a row is its sample's alone, a retried chunk gives the same rows.
"""
import itertools
import os
import socket
import sys
import time

from tqdm import tqdm

from .. import native
from .study import StudyError, evaluate

RAY_RETRIES = 4
RAY_CONNECT_TIMEOUT = 10.0     # s: an explicit --ray ADDRESS must answer within it, or the run is refused


def chunks(samples, size):
    """Lists of ``size`` items of the iterable ``samples`` (made as they are needed)."""
    it = iter(samples)
    while True:
        part = list(itertools.islice(it, size))
        if not part:
            return
        yield part


def default_workers():
    return os.cpu_count() or 1


def run_local(study, samples, on_rows, workers=None, chunk=None):
    """Chunks of ``chunk`` samples (default 4 per worker) in order, each batched on ``workers`` threads."""
    workers = default_workers() if workers is None else workers
    chunk = max(4 * workers, 4) if chunk is None else chunk
    for part in chunks(samples, chunk):
        on_rows(evaluate(study, part, threads=workers))


def _ray():
    try:
        import ray
    except ImportError:
        raise StudyError("the ray engine needs Ray: pip install 'urvm-mj[ray]' (or: pip install ray)") \
            from None
    return ray


def ray_address(address):
    """(host, port) of an explicit ``--ray`` address ``HOST:PORT`` or ``ray://HOST:PORT`` (IPv6 in
    brackets), None for "auto"; anything else refused."""
    if address == "auto":
        return None
    if not isinstance(address, str):
        raise StudyError(f"--ray must be a HOST:PORT address or 'auto', got {type(address).__name__} "
                         f"{address!r}")
    rest = address[len("ray://"):] if address.startswith("ray://") else address
    host, sep, port = rest.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not (sep and host and port.isdigit() and 0 < int(port) < 65536) or any(c.isspace() or c in "/[]"
                                                                                for c in host):
        raise StudyError(f"--ray {address}: need HOST:PORT (e.g. 10.0.0.5:6379, the head's "
                         f"`ray start --head --port`), ray://HOST:PORT, or --ray alone for a local Ray")
    return host, int(port)


# the HTTP/2 client preface and an empty SETTINGS frame: a gRPC server (Ray's GCS, the Ray client
# server) answers with a SETTINGS frame of its own (RFC 9113, 3.4)
_H2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes((0, 0, 0, 4, 0, 0, 0, 0, 0))
_H2_SETTINGS = 4


def reach_ray(address, timeout=RAY_CONNECT_TIMEOUT):
    """Refuse, before anything is claimed or run, a Ray that is not installed, or an explicit address
    where no gRPC server (a Ray head) answers within ``timeout`` s: ``ray.init`` would retry it for
    ever. (With ``RAY_USE_TLS`` set the address is only connected to: the handshake is TLS's.)"""
    where = ray_address(address)
    _ray()
    if where is None:
        return
    grpc = os.environ.get("RAY_USE_TLS", "0").lower() not in ("1", "true")
    at = f"{where[0]}:{where[1]}"
    hint = (f"start the head with `ray start --head --port {where[1]}` (its GCS port), or use --ray alone "
            f"for a local Ray")
    connected, reply = False, b""
    try:
        with socket.create_connection(where, timeout=timeout) as s:
            connected = True
            if grpc:
                s.sendall(_H2_PREFACE)
                while len(reply) < 9:
                    more = s.recv(9 - len(reply))
                    if not more:
                        break
                    reply += more
    except OSError as e:
        if not connected:
            why = f"no answer within {timeout:g} s" if isinstance(e, TimeoutError) else \
                (e.strerror or type(e).__name__)
            raise StudyError(f"--ray {address}: cannot start or reach Ray (nothing answers at {at}: {why}); "
                             f"{hint}") from None
        if not isinstance(e, TimeoutError):
            raise StudyError(f"--ray {address}: cannot start or reach Ray ({at} closed the connection: "
                             f"{e.strerror or type(e).__name__}); {hint}") from None
    if grpc and (len(reply) < 9 or reply[3] != _H2_SETTINGS):
        raise StudyError(f"--ray {address}: cannot start or reach Ray (something answers at {at}, but no "
                         f"gRPC server within {timeout:g} s: not a Ray head); {hint}")


def _installation():
    """(where this urvm_mj is imported from, whether its native library loads): a Ray worker must run
    the same package as the driver, or its rows would come from another build (e.g. the Python
    fallback of a source tree without the compiled library: the same physics to rounding, not the
    same bits)."""
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))     # .../urvm_mj
    return package, bool(native.available()[0])


def _chunk_task(study, samples, expected=None):
    if expected is not None and _installation() != tuple(expected):
        raise StudyError(f"a Ray worker imports urvm_mj from {_installation()[0]} (native library: "
                         f"{_installation()[1]}), the driver from {expected[0]} (native library: "
                         f"{expected[1]}): install the same urvm-mj where the workers run")
    return evaluate(study, samples, threads=1)


class _installed_cwd:
    """Ray adds the driver's current directory to every worker's sys.path (ahead of site-packages):
    run from a source checkout, the workers would import the checkout's urvm_mj instead of the
    installed one. ray.init is run from the directory that holds the urvm_mj the driver imports."""

    def __enter__(self):
        self.cwd = os.getcwd()
        os.chdir(os.path.dirname(_installation()[0]))

    def __exit__(self, *exc):
        os.chdir(self.cwd)


def run_ray(study, samples, on_rows, address="auto", workers=None, chunk=None, in_flight=None):
    """Chunks of ``chunk`` samples (default 4) as Ray tasks of one CPU each, at most ``in_flight``
    (default twice the cluster's CPUs) submitted at once; rows handed over as tasks finish."""
    ray = _ray()
    started = not ray.is_initialized()
    if started:
        kw = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
        try:
            with _installed_cwd():
                if address == "auto":   # our "auto": a new local Ray of its own (Ray's "auto" would join one)
                    ray.init(address="local", num_cpus=workers or default_workers(), **kw)
                else:
                    ray.init(address=address, **kw)
        except Exception as e:
            raise StudyError(f"--ray {address}: cannot start or reach Ray ({type(e).__name__}: {e})") from e
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        task = ray.remote(num_cpus=1, max_retries=RAY_RETRIES, retry_exceptions=False)(_chunk_task)
        ref = ray.put(study)
        expected = _installation()
        todo = chunks(samples, 4 if chunk is None else chunk)
        limit = in_flight or max(2 * cpus, 2)
        pending = {}
        part = next(todo, None)
        while part is not None or pending:
            while part is not None and len(pending) < limit:
                pending[task.remote(ref, part, expected)] = part
                part = next(todo, None)
            ready, _ = ray.wait(list(pending), num_returns=1)
            for r in ready:
                pending.pop(r)
                on_rows(ray.get(r))
    finally:
        if started:
            ray.shutdown()


class Progress:
    """Samples done / total with an ETA: tqdm on a terminal, else a plain line every ~10% or 30 s."""

    def __init__(self, label, total, done=0, stream=None, enabled=True):
        self.stream = stream or sys.stderr
        self.total, self.done, self.start_done = total, done, done
        self.enabled = enabled
        self._t0 = time.perf_counter()
        self._last_line, self._next = self._t0, 0.1
        self.bar = None
        if enabled and getattr(self.stream, "isatty", lambda: False)():
            self.bar = tqdm(total=total, initial=done, desc=label, unit="sample", file=self.stream)
        self.label = label

    def update(self, n):
        self.done += n
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(n)
            return
        now = time.perf_counter()
        frac = self.done / max(self.total, 1)
        if frac + 1e-12 >= self._next or now - self._last_line >= 30.0 or self.done >= self.total:
            el = now - self._t0
            rate = (self.done - self.start_done) / el if el > 0 else 0.0
            eta = (self.total - self.done) / rate if rate > 0 else float("nan")
            print(f"  {self.label}: {self.done}/{self.total} samples ({100 * frac:.0f}%), {el:.0f} s "
                  f"elapsed, ~{eta:.0f} s left", file=self.stream, flush=True)
            self._last_line = now
            while self._next <= frac + 1e-12:
                self._next += 0.1

    def close(self):
        if self.bar is not None:
            self.bar.close()
