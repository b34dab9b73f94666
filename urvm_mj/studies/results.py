"""A study's folder, written so that an interruption loses at most the samples in flight.

    DIR/NAME/study.json                  what was asked (study, seed, samples, space): --resume checks it
    DIR/NAME/results.parquet/part-*.parquet   the rows, one part per finished chunk of samples
    DIR/NAME/metrics.json                the summary, rewritten when the study completes
    DIR/NAME/*.png                       the study's figures (matplotlib optional)

``results.parquet`` is a parquet dataset (a folder of parts, as pyarrow, pandas, polars and duckdb
read it: ``pyarrow.parquet.read_table("DIR/NAME/results.parquet")``). A part is written to a hidden
temporary file, flushed to disk and renamed into place, so a part either exists whole or not at all
(Ctrl-C, SIGKILL, a lost machine); ``--resume`` reads the parts present, drops the temporary
leftovers, and runs only the samples no part holds, so no row is ever written twice.
``DIR/NAME/.lock`` (an OS lock, released even if the process dies) keeps two runs out of one folder.

Everything a run needs from the folder is checked when it is claimed, before a sample runs: that
DIR/NAME and results.parquet take new files, that study.json is readable and the same run, that every
part is readable, has the study's columns and holds only samples of this run (its indices and seeds)
-- each refusal names the file. A run that fails before it wrote a part leaves no folder it created.
"""
import json
import math
import os
import shutil
from pathlib import Path

from ..experiments.output import OutputError, probe_writable
from .spaces import sample_seed
from .study import StudyError

try:
    import fcntl
except ImportError:   # pragma: no cover - Windows
    fcntl = None

FORMAT = 1
PARTS = "results.parquet"


def _pa():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as e:   # pragma: no cover - pyarrow is a dependency
        raise StudyError("studies write parquet with pyarrow: pip install pyarrow") from e
    return pa, pq


def arrow_type(values, where):
    """The column type of a parameter whose values are ``values``: string, bool, int64 or float64."""
    pa, _ = _pa()
    vals = list(values)
    if all(isinstance(v, str) for v in vals):
        return pa.string()
    if all(isinstance(v, bool) for v in vals):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return pa.float64()
    raise StudyError(f"{where}: values must be all strings, all booleans or all numbers, got {vals!r}")


def schema(study):
    """The parquet schema of a study's rows (the same for every part)."""
    pa, _ = _pa()
    fields = [("id", pa.string()), ("index", pa.int64()), ("seed", pa.int64())]
    for d in study.space.dims:
        vals = getattr(d, "values", None) or getattr(d, "options", None)
        t = pa.float64() if vals is None else arrow_type(vals, f"study {study.name!r}: parameter {d.name!r}")
        fields.append((d.name, t))
    fields += [(m, pa.float64()) for m in study.metric_names]
    fields += [("status", pa.string()), ("message", pa.string()), ("wall_s", pa.float64())]
    return pa.schema(fields)


def _fsync_dir(path):
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _strict(x):
    """Standard JSON: NaN -> null, +-inf -> "inf" / "-inf" (json.dump would write NaN / Infinity)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: _strict(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_strict(v) for v in x]
    return x


def write_json(path, obj):
    """``obj`` as standard JSON at ``path``, atomically (temporary file, fsync, rename)."""
    path = Path(path)
    tmp = path.parent / f".{path.name}.tmp"
    with open(tmp, "w") as f:
        json.dump(_strict(obj), f, indent=2, sort_keys=True, default=_jsonable, allow_nan=False)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _jsonable(x):
    if hasattr(x, "item"):
        return x.item()
    return str(x)


class Folder:
    """DIR/NAME of one study run; ``with Folder(...) as f:`` holds its lock.

    mode: "new" (the folder must not exist or be empty), "resume" (it must hold the same study run;
    a missing folder starts fresh) or "overwrite" (whatever is there is removed).
    """

    def __init__(self, out, study, seed, samples, mode="new"):
        if mode not in ("new", "resume", "overwrite"):
            raise ValueError(f"Folder mode must be 'new', 'resume' or 'overwrite', got {mode!r}")
        self.out, self.study, self.seed, self.samples, self.mode = Path(out), study, seed, samples, mode
        self.path = self.out / study.name
        self.parts = self.path / PARTS
        self._fd = None
        self._made = []         # the folders this run created, innermost last
        self._written = False

    # -- claiming ---------------------------------------------------------------------------
    def __enter__(self):
        if self.out.exists() and not self.out.is_dir():
            raise StudyError(f"--out {self.out} is not a folder")
        self._made = [p for p in (*reversed(self.path.parents), self.path) if not p.exists()]
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise StudyError(f"cannot create {self.path}: {e}") from e
        try:
            self._lock()
            self._prepare()
        except BaseException:
            self._forget()      # under the lock: no other run can have entered what is removed
            self._unlock()
            raise
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and not self._written:
            self._forget()
        self._unlock()
        return False

    def _forget(self):
        """Remove what this run created when it wrote no part (a folder it found is left as it was);
        only while it holds the lock (a run refused by the lock may have raced another into a new
        folder: that one is the other's)."""
        if not self._made or self._fd is None:
            return
        shutil.rmtree(self._made[0], ignore_errors=True)

    def _lock(self):
        lock = self.path / ".lock"
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as e:
            raise StudyError(f"cannot write in {self.path}: {e}") from e
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise StudyError(f"another run is writing {self.path} (lock {lock}); wait for it or choose "
                                 f"another --out") from None
        self._fd = fd

    def _unlock(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def _config(self):
        return {"format": FORMAT, "study": self.study.name, "seed": self.seed, "samples": self.samples,
                "duration": self.study.duration, "space": self.study.space.describe(),
                "columns": list(self.study.columns)}

    def _prepare(self):
        try:
            self._prepare_files()
        except OSError as e:       # a file or folder in DIR/NAME that cannot be read, removed or written
            where = f" ({e.filename})" if e.filename else ""
            raise StudyError(f"cannot use {self.path}: {e.strerror or e}{where}") from e

    def _prepare_files(self):
        cfg_path = self.path / "study.json"
        self._writable(self.path)
        content = [p for p in self.path.iterdir() if p.name != ".lock"]
        if self.mode == "overwrite":
            for p in content:
                shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
            content = []
        if content and self.mode == "new":
            raise StudyError(f"{self.path} already holds a study run; --resume to finish it, --overwrite to "
                             f"start again, or choose another --out")
        if content and self.mode == "resume":
            if not cfg_path.is_file():
                raise StudyError(f"{self.path} is not a study folder (no study.json); choose another --out "
                                 f"or --overwrite")
            old = read_config(self.path)
            new = json.loads(json.dumps(_strict(self._config()), default=_jsonable))
            diff = sorted(k for k in new if old.get(k) != new[k])
            if diff:
                what = ", ".join(f"{k}: {old.get(k)!r} there, {new[k]!r} asked" for k in diff
                                 if k in ("study", "seed", "samples", "duration", "format"))
                raise StudyError(f"--resume: {self.path} holds another run ({what or ', '.join(diff)}); "
                                 f"resume with the same --samples and --seed, or --overwrite")
        if self.parts.exists() and not self.parts.is_dir():
            raise StudyError(f"{self.parts} is not a folder; --overwrite to start again, or choose another "
                             f"--out")
        self.parts.mkdir(exist_ok=True)
        self._writable(self.parts)
        for p in self.parts.iterdir():          # a part being written when the run was killed
            if p.name.startswith("."):
                p.unlink()
        self._check_parts()
        if not cfg_path.is_file():
            write_json(cfg_path, self._config())

    @staticmethod
    def _writable(folder):
        try:
            probe_writable(folder)
        except OutputError as e:
            raise StudyError(f"{e}; a study writes its parts, metrics.json and figures there") from None

    def _check_parts(self):
        """{part: indices} of the parts present, each one readable, with this study's columns and
        only samples of this run (indices below --samples, their seeds): else an error naming it."""
        want = schema(self.study)
        held, where = {}, {}
        for p in sorted(self.parts.glob("part-*.parquet")):
            got = _part_schema(p)
            if not got.equals(want, check_metadata=False):
                raise StudyError(f"{p} is not a part of this study: its columns differ "
                                 f"({_schema_diff(got, want)}); remove it, or --overwrite to start again")
            cols = _read_part(p, columns=["index", "seed"])
            idx, seeds = cols.column("index").to_pylist(), cols.column("seed").to_pylist()
            beyond = sorted((i for i in idx if i is None or not 0 <= i < self.samples),
                            key=lambda i: -1 if i is None else i)
            if beyond:
                raise StudyError(f"{p} holds samples beyond the {self.samples} of this run: indices "
                                 f"{beyond[:10]}; it comes from another run: remove it, or --overwrite")
            foreign = sorted(i for i, sd in zip(idx, seeds) if sd != sample_seed(self.seed, i))
            if foreign:
                raise StudyError(f"{p} holds rows of another study seed (samples {foreign[:10]}); remove it, "
                                 f"or --overwrite")
            for i in idx:
                if i in where:
                    raise StudyError(f"sample {i} is held twice, by {where[i]} and {p}; remove one of them")
                where[i] = p
            held[p] = idx
        return held

    # -- rows -------------------------------------------------------------------------------
    def done(self):
        """The sample indices the parts hold."""
        out = set()
        for p in sorted(self.parts.glob("part-*.parquet")):
            out.update(_read_part(p, columns=["index"]).column("index").to_pylist())
        return out

    def write_part(self, rows):
        """Append ``rows`` as one part, atomically; the part is named by its first and last index."""
        if not rows:
            return None
        pa, pq = _pa()
        table = pa.Table.from_pylist(rows, schema=schema(self.study))
        idx = [r["index"] for r in rows]
        name = f"part-{min(idx):06d}-{max(idx):06d}-{len(idx)}.parquet"
        final = self.parts / name
        if final.exists():
            raise StudyError(f"{final} exists: these samples were already written")
        tmp = self.parts / f".{name}.tmp"
        with open(tmp, "wb") as f:
            pq.write_table(table, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, final)
        self._written = True
        _fsync_dir(self.parts)
        return final


def read_config(folder):
    """study.json of a study folder as a dict, or an error naming the file (missing, damaged, not
    a study's)."""
    path = Path(folder) / "study.json"
    if not path.is_file():
        raise StudyError(f"{folder} is not a study folder (no study.json)")
    try:
        cfg = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise StudyError(f"{path} cannot be read ({type(e).__name__}: {e}): the folder is damaged; run the "
                         f"study again with --overwrite") from None
    if not isinstance(cfg, dict) or not isinstance(cfg.get("study"), str) or isinstance(
            cfg.get("seed"), bool) or not isinstance(cfg.get("seed"), int):
        raise StudyError(f"{path} is not a study's record (needs \"study\" and \"seed\"): the folder is "
                         f"damaged; run the study again with --overwrite")
    return cfg


def _read_part(path, columns=None):
    _, pq = _pa()
    try:
        return pq.read_table(path, columns=columns)
    except Exception as e:    # pyarrow's ArrowInvalid, OSError, a missing column: name the file
        raise StudyError(f"{path} cannot be read as a results part ({type(e).__name__}: {e}); remove it "
                         f"(--resume runs its samples again)") from None


def _part_schema(path):
    _, pq = _pa()
    try:
        return pq.read_schema(path)
    except Exception as e:
        raise StudyError(f"{path} cannot be read as a results part ({type(e).__name__}: {e}); remove it "
                         f"(--resume runs its samples again)") from None


def _schema_diff(got, want):
    g, w = {f.name: f.type for f in got}, {f.name: f.type for f in want}
    out = []
    if sorted(set(w) - set(g)):
        out.append(f"missing {sorted(set(w) - set(g))[:5]}")
    if sorted(set(g) - set(w)):
        out.append(f"unknown {sorted(set(g) - set(w))[:5]}")
    typed = [f"{n}: {g[n]} instead of {w[n]}" for n in w if n in g and g[n] != w[n]]
    if typed:
        out.append(", ".join(typed[:5]))
    return "; ".join(out) or "another column order"


def read_table(folder, study=None):
    """The rows of a study folder (DIR/NAME) as a pyarrow Table sorted by index; an index held twice,
    or a part that cannot be read or whose columns are not the others' (``study``'s, when given), is an
    error naming it."""
    pa, pq = _pa()
    parts = Path(folder) / PARTS
    files = sorted(parts.glob("part-*.parquet")) if parts.is_dir() else []
    if not files:
        raise StudyError(f"{folder} holds no results ({parts} has no parts)")
    want = schema(study) if study is not None else _part_schema(files[0])
    for p in files:
        got = _part_schema(p)
        if not got.equals(want, check_metadata=False):
            whose = f"study {study.name!r}'s" if study is not None else f"those of {files[0].name}"
            raise StudyError(f"{p}: its columns are not {whose} ({_schema_diff(got, want)}); it comes from "
                             f"another study: remove it")
    table = pa.concat_tables([_read_part(p) for p in files])
    idx = table.column("index").to_pylist()
    if len(set(idx)) != len(idx):
        seen, dup = set(), set()
        for i in idx:
            (dup if i in seen else seen).add(i)
        raise StudyError(f"{folder}: samples written twice: {sorted(dup)[:10]}")
    order = sorted(range(len(idx)), key=idx.__getitem__)
    return table.take(pa.array(order, type=pa.int64()))


def columns(table):
    """{name: list} of a Table."""
    return {n: table.column(n).to_pylist() for n in table.column_names}


def _quantile(sorted_vals, q):
    """Linear-interpolation quantile of a sorted list (numpy's default method)."""
    pos = q * (len(sorted_vals) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(sorted_vals) - 1)
    return sorted_vals[lo] + (sorted_vals[hi] - sorted_vals[lo]) * (pos - lo)


def summary(study, table, expected):
    """metrics.json: counts by status, per-metric statistics over the ok rows, the study's own summary."""
    cols = columns(table)
    status = cols["status"]
    counts = {s: status.count(s) for s in sorted(set(status))}
    ok = [i for i, s in enumerate(status) if s == "ok"]
    stats = {}
    for m in study.metric_names:
        vals = sorted(v for v in (cols[m][i] for i in ok) if v is not None and math.isfinite(v))
        if not vals:
            stats[m] = {"count": 0}
            continue
        mean = math.fsum(vals) / len(vals)
        stats[m] = {"count": len(vals), "mean": mean, "min": vals[0], "max": vals[-1],
                    "p05": _quantile(vals, 0.05), "median": _quantile(vals, 0.5),
                    "p95": _quantile(vals, 0.95)}
    failures = [{"id": cols["id"][i], "status": status[i], "message": cols["message"][i]}
                for i in range(len(status)) if status[i] != "ok"][:20]
    out = {"study": study.name, "title": study.title, "samples": expected, "rows": len(status),
           "complete": len(status) == expected, "status": counts, "metrics": stats,
           "failures_first_20": failures, "wall_s_total": math.fsum(cols["wall_s"])}
    if study.summary is not None:
        out["summary"] = study.summary(cols)
    return out
