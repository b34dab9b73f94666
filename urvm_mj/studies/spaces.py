"""Scenario spaces: named parameters on grids or drawn at random, and their product.

A ``Space`` is a tuple of dimensions. The grid dimensions (``Grid``) span a Cartesian product, the
last varying fastest; the random ones (``Uniform``, ``Normal``, ``LogUniform``, ``Choice``) are
drawn per sample; ``points`` are explicit samples placed first (e.g. the thesis' own scenario).
Sample ``i`` of a space with grid size G is: point i (i < P), else grid point (i - P) mod G with
the random dimensions drawn at index i. So a sample depends only on (space, study seed, i): its
id ``s<i>`` and its seed are stable whatever the sample count, the engine or the workers.

The draws are counter based (splitmix64 of (study seed, crc32 of the dimension's name, i), as the
sensors' noise, ``urvm_mj.control.sensors``): adding a dimension does not move the others, and no
library's random stream (whose algorithms may change between versions) is involved.
"""
import math
import zlib
from dataclasses import dataclass

from ..control.sensors import stream_key, uniforms

MASK63 = (1 << 63) - 1


def _name(name, what):
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"{what}: a parameter name must be an identifier string, got {name!r}")
    return name


def _finite(x, where):
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise ValueError(f"{where}: need a finite number, got {x!r}")
    return float(x)


class Dimension:
    """One named parameter of a space. A random dimension (``random = True``) maps the sample's two
    uniforms to its value with ``value(u1, u2)``; a grid (``random = False``) lists its values."""
    name: str
    random = True


def _range(dim, kind, low_bound=-math.inf):
    """The checked (low, high) of a ranged dimension: finite, low_bound < low < high."""
    lo = _finite(dim.low, f"{kind} {dim.name!r}: low")
    hi = _finite(dim.high, f"{kind} {dim.name!r}: high")
    if not low_bound < lo < hi:
        need = "low < high" if low_bound == -math.inf else f"{low_bound:g} < low < high"
        raise ValueError(f"{kind} {dim.name!r}: need {need}, got low={lo}, high={hi}")


@dataclass(frozen=True)
class Grid(Dimension):
    """Every value of ``values`` (a non-empty sequence), combined with the other grids."""
    name: str
    values: tuple
    random = False

    def __post_init__(self):
        _name(self.name, "Grid")
        if isinstance(self.values, (str, bytes)) or not len(tuple(self.values)):
            raise ValueError(f"Grid {self.name!r}: values must be a non-empty sequence, got {self.values!r}")
        object.__setattr__(self, "values", tuple(self.values))


@dataclass(frozen=True)
class Uniform(Dimension):
    name: str
    low: float
    high: float

    def __post_init__(self):
        _name(self.name, "Uniform")
        _range(self, "Uniform")

    def value(self, u1, u2):
        return self.low + (self.high - self.low) * u2


@dataclass(frozen=True)
class LogUniform(Dimension):
    """exp(uniform(log low, log high)): scale factors, rates, limits."""
    name: str
    low: float
    high: float

    def __post_init__(self):
        _name(self.name, "LogUniform")
        _range(self, "LogUniform", low_bound=0.0)

    def value(self, u1, u2):
        a, b = math.log(self.low), math.log(self.high)
        return min(max(math.exp(a + (b - a) * u2), self.low), self.high)


@dataclass(frozen=True)
class Normal(Dimension):
    """mean + sd n, n ~ N(0, 1) (Box-Muller on the sample's two uniforms); optionally clipped."""
    name: str
    mean: float
    sd: float
    low: float = -math.inf
    high: float = math.inf

    def __post_init__(self):
        _name(self.name, "Normal")
        _finite(self.mean, f"Normal {self.name!r}: mean")
        if _finite(self.sd, f"Normal {self.name!r}: sd") <= 0:
            raise ValueError(f"Normal {self.name!r}: need sd > 0, got {self.sd}")
        if not self.low < self.high:
            raise ValueError(f"Normal {self.name!r}: need low < high, got low={self.low}, high={self.high}")

    def value(self, u1, u2):
        n = math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
        return min(max(self.mean + self.sd * n, self.low), self.high)


@dataclass(frozen=True)
class Choice(Dimension):
    """One of ``options`` (a non-empty sequence), equally likely."""
    name: str
    options: tuple

    def __post_init__(self):
        _name(self.name, "Choice")
        if isinstance(self.options, (str, bytes)) or not len(tuple(self.options)):
            raise ValueError(f"Choice {self.name!r}: options must be a non-empty sequence, "
                             f"got {self.options!r}")
        object.__setattr__(self, "options", tuple(self.options))

    def value(self, u1, u2):
        return self.options[min(int(u2 * len(self.options)), len(self.options) - 1)]


def sample_seed(study_seed, index):
    """The seed of sample ``index``: 63 bits (an int64 column), splitmix64 of (seed, index)."""
    return stream_key(study_seed, index, 1) & MASK63


def sample_id(index):
    return f"s{index:06d}"


def index_of(sample):
    """The index of an id ``s<digits>``; a clear error otherwise."""
    if not (isinstance(sample, str) and len(sample) > 1 and sample[0] == "s" and sample[1:].isdigit()):
        raise ValueError(f"a sample id looks like 's000042', got {sample!r}")
    return int(sample[1:])


class Space:
    """Space(*dimensions, points=()): see the module docstring. ``size`` is None when a dimension is
    random (any number of samples), else the grid size plus the points."""

    def __init__(self, *dims, points=()):
        names = []
        for d in dims:
            if not isinstance(d, Dimension):
                raise ValueError(f"Space: {d!r} is not a dimension (Grid, Uniform, LogUniform, Normal, "
                                 f"Choice)")
            names.append(d.name)
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"Space: parameter(s) named twice: {dup}")
        self.dims = tuple(dims)
        self.names = tuple(names)
        self.grids = tuple(d for d in dims if not d.random)
        self.randoms = tuple(d for d in dims if d.random)
        self.grid_size = math.prod(len(g.values) for g in self.grids)
        pts = []
        for k, p in enumerate(points):
            if not isinstance(p, dict) or set(p) != set(names):
                missing = sorted(set(names) - set(p)) if isinstance(p, dict) else names
                extra = sorted(set(p) - set(names)) if isinstance(p, dict) else []
                raise ValueError(f"Space: points[{k}] must give every parameter ({', '.join(names)}); "
                                 f"missing {missing}, unknown {extra}")
            pts.append({n: p[n] for n in names})
        self.points = tuple(pts)

    @property
    def size(self):
        return None if self.randoms else len(self.points) + self.grid_size

    def product(self, other):
        """The space of both spaces' dimensions (the grids multiply; no points)."""
        return Space(*self.dims, *other.dims)

    def sample(self, index, seed=0):
        """The parameters (dict in dimension order) of sample ``index`` for the study seed ``seed``."""
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            raise ValueError(f"sample index must be an integer >= 0, got {index!r}")
        if self.size is not None and index >= self.size:
            raise ValueError(f"sample index {index} is beyond this grid's {self.size} samples")
        if index < len(self.points):
            return dict(self.points[index])
        g = (index - len(self.points)) % self.grid_size
        pos = {}
        for d in reversed(self.grids):
            g, r = divmod(g, len(d.values))
            pos[d.name] = d.values[r]
        out = {}
        for d in self.dims:
            if d.random:
                key = stream_key(seed, zlib.crc32(d.name.encode()), 0)
                out[d.name] = d.value(*uniforms(key, index))
            else:
                out[d.name] = pos[d.name]
        return out

    def describe(self):
        return {"dimensions": [repr(d) for d in self.dims], "points": list(self.points), "size": self.size}
