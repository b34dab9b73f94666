"""Growing paths (end-effector path, vehicle trail) without re-logging an ever-growing strip.

The path is cut into chunks of ``CHUNK`` samples, chunk k logged at entity ``<path>/<k>``. Each
sample re-logs only its own chunk's strip so far (at most CHUNK points), so the cost per sample is
bounded. A finished chunk keeps its last strip, so at any time cursor the viewer's latest-at query
shows every finished chunk whole, the current chunk up to the cursor, and nothing of the future:
the path grows with time in any view, without a visible-time-range setting. Each chunk starts at
the previous chunk's last point so the path has no gaps.
"""
import numpy as np
import pyarrow as pa
import rerun as rr

CHUNK = 32
_STRIP_TYPE = rr.components.LineStrip3DBatch._ARROW_DATATYPE


def strips_column(points, starts, ends):
    """Strip k = points[starts[k]:ends[k]] for every k, as one Arrow array of LineStrip3D (built
    in bulk: rerun's own conversion goes strip by strip in Python)."""
    starts, ends = np.asarray(starts, dtype=np.int64), np.asarray(ends, dtype=np.int64)
    lengths = ends - starts
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    idx = np.repeat(starts - offsets[:-1], lengths) + np.arange(offsets[-1])
    flat = pa.array(np.asarray(points, dtype=np.float32)[idx].reshape(-1), type=pa.float32())
    values = pa.FixedSizeListArray.from_arrays(flat, type=_STRIP_TYPE.value_type)
    return pa.ListArray.from_arrays(pa.array(offsets.astype(np.int32)), values, type=_STRIP_TYPE)


class GrowingPath:
    """One growing path; feed it consecutive samples with ``log`` (any slicing of the run)."""

    def __init__(self, path, color, radius=0.004, chunk=CHUNK):
        self.path, self.chunk = path, int(chunk)
        self.color, self.radius = color, radius
        self._n = 0                        # samples seen so far
        self._tail = np.zeros((0, 3))      # the points the next sample's strip may start from
        self._styled = set()

    def log(self, rec, timeline, times, points, kind="duration"):
        """Log samples ``points`` (n x 3) at ``times`` (n,) on ``timeline``."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        times = np.asarray(times)
        n, K = len(points), self.chunk
        if n == 0:
            return
        buf = np.vstack([self._tail, points])
        base = self._n - len(self._tail)             # global sample index of buf[0]
        i = self._n + np.arange(n)
        c = i // K
        start = np.maximum(c * K - 1, 0) - base      # sample i draws samples max(cK - 1, 0) .. i
        end = i + 1 - base
        for chunk in np.unique(c):
            rows = c == chunk
            path = f"{self.path}/{chunk}"
            if chunk not in self._styled:
                rec.log(path, rr.LineStrips3D.from_fields(colors=[self.color], radii=[self.radius]),
                        static=True)
                self._styled.add(chunk)
            strips = strips_column(buf, start[rows], end[rows])
            rec.send_columns(path, indexes=[rr.TimeColumn(timeline, **{kind: times[rows]})],
                             columns=rr.LineStrips3D.columns(strips=strips))
        self._n += n
        keep = max((self._n // K) * K - 1, 0) - base
        self._tail = buf[keep:]


def assemble(strips_by_chunk):
    """The whole path from the last strip of each chunk (chunk index -> list of strips); the
    inverse of GrowingPath's cutting, used by tests and by readers of a recording."""
    out = []
    for k, c in enumerate(sorted(strips_by_chunk)):
        s = np.asarray(strips_by_chunk[c][-1])
        out.append(s if k == 0 else s[1:])
    return np.vstack(out)
