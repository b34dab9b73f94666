"""Progress of long runs on stderr, cheap to call every step: one tqdm bar per run when the stream
is a terminal; when it is not (a log file, CI, a pipe), a plain line every ~10% (or every
``every_s`` seconds, whichever comes first) and at the end, so logs stay short and readable.
tqdm is a core dependency (dm-control requires it too)."""
import sys
import time

from tqdm import tqdm


def _is_terminal(stream):
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except ValueError:      # a closed stream
        return False


class Progress:
    """``update(done)`` with the count done so far out of ``total`` (or ``advance(n)`` by n).

    bar: True / False force the tqdm bar / the plain lines; None (default) chooses by whether
    ``stream`` (default: stderr) is a terminal. done: the count already done before this run (a
    resumed run); unit: what is counted ("step", "sample", ...)."""

    def __init__(self, label, total, stream=None, enabled=True, bar=None, done=0, unit="step", every_s=30.0):
        self.label, self.total = label, max(int(total), 1)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.unit, self.every_s = unit, every_s
        self._done = self._start = int(done)
        self._next = 0.1 * (int(10 * self._done / self.total) + 1)
        self._t0 = self._last = time.perf_counter()
        self._bar = None
        if enabled and (_is_terminal(self.stream) if bar is None else bar):
            self._bar = tqdm(total=self.total, initial=self._done, desc=f"  {label}", file=self.stream,
                             unit=unit, unit_scale=self.total >= 10_000, mininterval=0.2,
                             dynamic_ncols=True, leave=True)

    def advance(self, n=1):
        self.update(self._done + n)

    def update(self, done):
        if not self.enabled:
            return
        if self._bar is not None:
            if done > self._done:
                self._bar.update(done - self._done)
                self._done = done
            if done >= self.total:
                self.close()
            return
        self._done = done
        frac = done / self.total
        finished = done >= self.total
        if frac + 1e-12 >= self._next or finished or time.perf_counter() - self._last >= self.every_s:
            now = time.perf_counter()
            el = now - self._t0
            rate = (done - self._start) / el if el > 0 else 0.0
            left = f"~{(self.total - done) / rate:.0f} s left" if rate > 0 else "? s left"
            print(f"  {self.label}: {100 * frac:5.1f}%  ({done}/{self.total} {self.unit}s, "
                  f"{el:.1f} s elapsed, {left})", file=self.stream, flush=True)
            self._last = now
            while self._next <= frac + 1e-12:
                self._next += 0.1
            if finished:
                self.enabled = False     # the end is reported once

    def close(self):
        """End the bar (the last ``update`` does it; call it when a run stops early)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        self.enabled = False


class Silent(Progress):
    def __init__(self, *a, **k):
        super().__init__("", 1, enabled=False)
