"""Progress of long runs on stderr: a line every ~10% (and at the end), cheap to call per step."""
import sys
import time


class Progress:
    def __init__(self, label, total, stream=None, enabled=True):
        self.label, self.total = label, max(int(total), 1)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self._next = 0.1
        self._t0 = time.perf_counter()

    def update(self, done):
        if not self.enabled:
            return
        frac = done / self.total
        if frac + 1e-12 >= self._next or done >= self.total:
            el = time.perf_counter() - self._t0
            eta = el / max(frac, 1e-9) - el
            print(f"  {self.label}: {100 * frac:5.1f}%  ({el:.1f} s elapsed, ~{eta:.0f} s left)",
                  file=self.stream, flush=True)
            while self._next <= frac + 1e-12:
                self._next += 0.1


class Silent(Progress):
    def __init__(self, *a, **k):
        super().__init__("", 1, enabled=False)
