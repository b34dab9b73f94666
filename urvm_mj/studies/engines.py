"""Where a study's samples run: ``local`` (this process, ``loop.run_many`` on threads: the compiled
loop releases the GIL) or ``ray`` (tasks on a Ray cluster, each a chunk of samples run on one
thread). Both hand each finished chunk's rows to ``on_rows`` as it comes back; a row depends only on
its sample, so the table is the same bits whatever the engine, the workers and the chunking.

Ray (optional: ``pip install 'urvm-mj[ray]'``): ``address="auto"`` starts a local Ray for this run
(stopped at the end), any other address joins that cluster (``ray start --head`` on a machine, then
``--ray HOST:PORT``). A task whose worker process dies is run again by Ray (``max_retries``), and
since a row is its sample's alone, a retried chunk gives the same rows.
"""
import os
import sys
import time

from .study import StudyError, evaluate

RAY_RETRIES = 4


def chunks(samples, size):
    for i in range(0, len(samples), size):
        yield samples[i:i + size]


def default_workers():
    return os.cpu_count() or 1


def run_local(study, samples, on_rows, workers=None, chunk=None):
    """Chunks of ``chunk`` samples (default 4 per worker) in order, each batched on ``workers`` threads."""
    workers = default_workers() if workers is None else workers
    chunk = chunk or max(4 * workers, 4)
    for part in chunks(samples, chunk):
        on_rows(evaluate(study, part, threads=workers))


def _ray():
    try:
        import ray
    except ImportError:
        raise StudyError("the ray engine needs Ray: pip install 'urvm-mj[ray]' (or: pip install ray)") \
            from None
    return ray


def _installation():
    """(where this urvm_mj is imported from, whether its native library loads): a Ray worker must run
    the same package as the driver, or its rows would come from another build (e.g. the Python
    fallback of a source tree without the compiled library: the same physics to rounding, not the
    same bits)."""
    from .. import native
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
        todo = list(chunks(samples, chunk or 4))
        limit = in_flight or max(2 * cpus, 2)
        pending = {}
        while todo or pending:
            while todo and len(pending) < limit:
                part = todo.pop(0)
                pending[task.remote(ref, part, expected)] = part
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
            try:
                from tqdm import tqdm
                self.bar = tqdm(total=total, initial=done, desc=label, unit="sample", file=self.stream)
            except ImportError:
                self.bar = None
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
