"""Independent pieces of work run in forked child processes, their results in order.

:func:`in_order` runs ``work(item)`` for each item, up to ``jobs`` of them at a time,
each in a child forked from this process at the moment it starts (so it sees this
process's state then, and changes nothing here), and yields the results in the items'
order, whatever order the children finish in. A caller that stops reading (a result
it was looking for came) kills the children still running. With ``jobs <= 1`` the
work runs here, one item after the other, lazily: what the caller does with a result
decides whether the next item runs at all (and so in a daemon process, which may not
have children: a bench run's).

A child's log records are not written by the child: :func:`captured_logs` collects
them (with a mark of how far the work had got) for the caller to :func:`replay` with
the results it keeps. The caller decides what of a child's result to keep; for the
same results, the same decisions are made for any ``jobs`` (the planner's plans do not
depend on it).

A child's wall-clock cap comes back as :class:`PlanningTimeout`, a planning failure
as :class:`PlanningFailed` with its message, anything else as a :class:`ChildFailed`
that carries the child's traceback.
"""

from __future__ import annotations

import logging
import os
import sys
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

from tamp_tether.errors import PlanningFailed, PlanningTimeout

T = TypeVar("T")
R = TypeVar("R")


class ChildFailed(RuntimeError):
    """A child process raised something other than a planning failure (a bug); the
    message holds its traceback."""


def default_jobs() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def in_order(work: Callable[[T], R], items: Iterable[T], jobs: int) -> Iterator[R]:
    """``work(item)`` for each item, the results in the items' order (see the module)."""
    import multiprocessing  # here: the CLI imports this module for default_jobs alone

    if jobs <= 1 or multiprocessing.current_process().daemon:  # a daemon has no children
        for item in items:
            yield work(item)
        return
    ctx = multiprocessing.get_context("fork")
    running: deque[tuple[Any, Any]] = deque()  # (process, reading end), in item order
    pending = iter(items)

    def start() -> None:
        item = next(pending, _END)
        if item is _END:
            return
        read, write = ctx.Pipe(duplex=False)
        sys.stdout.flush()  # a child must not write out this process's buffers again
        sys.stderr.flush()
        proc = ctx.Process(target=_child, args=(work, item, write), daemon=True)
        proc.start()
        write.close()
        running.append((proc, read))

    try:
        for _ in range(jobs):
            start()
        while running:
            proc, read = running.popleft()
            try:
                kind, value = read.recv()
            except EOFError:
                proc.join()
                raise ChildFailed(f"a child process ended without a result (exit code "
                                  f"{proc.exitcode})") from None
            finally:
                read.close()
            proc.join()
            if kind != "result":
                raise _rebuilt(kind, value)
            yield value
            start()
    finally:
        for proc, read in running:
            proc.kill()
            proc.join()
            read.close()


_END = object()
_IN_CHILD = False


def in_child() -> bool:
    """This process is a child of :func:`in_order`."""
    return _IN_CHILD


class _Collect(logging.Handler):
    def __init__(self, mark: Callable[[], int]) -> None:
        super().__init__(logging.NOTSET)
        self.mark = mark
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.exc_info and not record.exc_text:
            record.exc_text = logging.Formatter().formatException(record.exc_info)
        record.msg, record.args, record.exc_info = record.getMessage(), None, None
        record.fork_mark = self.mark()
        self.records.append(record)


@contextmanager
def captured_logs(mark: Callable[[], int]) -> Iterator[list[logging.LogRecord]]:
    """Within the block, the log records that reach the root logger's handlers are
    collected into the list it gives instead of written; each carries ``fork_mark``,
    ``mark()`` when it was made."""
    root = logging.getLogger()
    collect = _Collect(mark)
    handlers, root.handlers = root.handlers, [collect]
    try:
        yield collect.records
    finally:
        root.handlers = handlers


def replay(records: Iterable[logging.LogRecord], upto: int | None = None) -> None:
    """Hand collected records to their loggers here (those marked at most ``upto``)."""
    for r in records:
        if upto is None or r.fork_mark <= upto:
            logging.getLogger(r.name).handle(r)


def _child(work, item, write) -> None:
    global _IN_CHILD
    _IN_CHILD = True
    try:
        out: tuple[str, Any] = ("result", work(item))
    except PlanningTimeout as exc:
        out = ("timeout", (exc.limit, exc.where, exc.last))
    except PlanningFailed as exc:
        out = ("failed", str(exc))
    except BaseException as exc:  # every failure goes back to the parent
        out = ("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}")
    try:
        write.send(out)
    finally:
        write.close()


def _rebuilt(kind: str, value: Any) -> BaseException:
    """A child's exception as raised here."""
    if kind == "timeout":
        return PlanningTimeout(*value)
    if kind == "failed":
        return PlanningFailed(value)
    return ChildFailed(value)
