"""The code blocks of README.md and docs/**/*.md marked runnable: a ``<!-- runnable -->`` line right
before a fenced ```python block (an HTML comment: invisible on GitHub and in the mkdocs site)."""
import re
from dataclasses import dataclass
from pathlib import Path

CHECKOUT = Path(__file__).resolve().parents[2]
MARKER = "<!-- runnable -->"
_FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})\s*([\w+-]*)")


@dataclass(frozen=True)
class Block:
    path: Path
    line: int        # 1-based line of the code's first line
    code: str

    @property
    def id(self):
        return f"{self.path.relative_to(CHECKOUT).as_posix()}:{self.line}"


def pages():
    return [CHECKOUT / "README.md", *sorted((CHECKOUT / "docs").rglob("*.md"))]


def blocks(path):
    """The runnable blocks of one Markdown file. A marker that is not followed (blank lines
    allowed) by a ```python fence is an error, so that a typo cannot silently skip an example."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    out, i = [], 0
    while i < len(lines):
        if lines[i].strip() != MARKER:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].strip():
            j += 1
        m = _FENCE.match(lines[j]) if j < len(lines) else None
        if m is None or m.group(3) != "python":
            raise ValueError(f"{path}:{i + 1}: {MARKER} must be followed by a ```python block")
        indent, fence = m.group(1), m.group(2)
        k = j + 1
        while k < len(lines) and not lines[k].strip().startswith(fence):
            k += 1
        if k == len(lines):
            raise ValueError(f"{path}:{j + 1}: the runnable block is never closed")
        code = "\n".join(ln[len(indent):] if ln.startswith(indent) else ln for ln in lines[j + 1:k])
        out.append(Block(Path(path).resolve(), j + 2, code + "\n"))
        i = k + 1
    return out


def all_blocks():
    return [b for p in pages() for b in blocks(p)]
