"""Rerun visualization of urvm-mj runs (filled in by the [viz] issue)."""


def record(result, path, sink="save", realtime=False):
    """Write ``result`` as a Rerun recording at ``path`` (placeholder until [viz] lands: no-op)."""
    return None
