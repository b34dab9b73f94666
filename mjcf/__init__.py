"""The MJCF models shipped with urvm-mj (the top-level ``mjcf/`` folder)."""
from pathlib import Path

DIR = Path(__file__).resolve().parent


def path(name: str = "urvm.xml") -> Path:
    """Absolute path of a shipped model file, e.g. ``path("urvm.xml")``."""
    p = DIR / name
    if not p.is_file():
        shipped = sorted(q.name for q in DIR.glob("*.xml"))
        raise FileNotFoundError(f"no shipped MJCF named {name!r}; shipped: {shipped}")
    return p
