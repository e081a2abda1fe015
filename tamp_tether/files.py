"""Reading an input file with a bound on its size: the one place the scenario
reader, the robot-model reader and the plan reader take their bytes from."""

from __future__ import annotations

from pathlib import Path


class FileProblem(Exception):
    """The file cannot be read as asked. Attributes: expected, got (for the caller's
    one-line error, which names the file and the key)."""

    def __init__(self, expected: str, got: str) -> None:
        super().__init__(f"expected {expected}, got {got}")
        self.expected, self.got = expected, got


def _size_text(n: int) -> str:
    return f"{n >> 20} MiB" if n >= 1 << 20 and n % (1 << 20) == 0 else f"{n / 1e6:g} MB"


def read_bounded(path: Path, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    Args:
        what: What the file should be, for the messages ("plan file", "URDF").

    Raises:
        FileProblem: missing, not a regular file, larger, or unreadable.
    """
    try:
        if not path.exists():
            raise FileProblem(f"an existing {what}", "no such file")
        if not path.is_file():
            raise FileProblem(f"a {what}", "not a regular file")
        size = path.stat().st_size
        if size > max_bytes:
            raise FileProblem(f"a {what} of at most {_size_text(max_bytes)}", f"{size} bytes")
        with path.open("rb") as f:
            data = f.read(max_bytes + 1)  # the size may change under us
    except OSError as exc:
        raise FileProblem(f"a readable {what}", exc.strerror or type(exc).__name__) from None
    if len(data) > max_bytes:
        raise FileProblem(f"a {what} of at most {_size_text(max_bytes)}",
                          f"more than {max_bytes} bytes")
    return data
