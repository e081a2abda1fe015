"""Handing the memory the process has freed back to the system.

A four-arm solve allocates and frees a great deal between the master's replans
(Alg. 1's runs, the motions of master plans given up, the collision world's query
data of pair modes met once). CPython and the C allocator keep what was freed for
reuse, so the process's resident size only grows, and the pieces of the job that
come after planning (timing, the plan file's content, the validator's own world)
add to that high-water mark rather than reuse it. :func:`release` collects
Python's garbage and asks glibc to return its free pages (``malloc_trim``); on a C
library without it only the collection runs. Nothing the planner decides depends on
it: it frees only what nothing refers to.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
from functools import cache


@cache
def _trim():
    """glibc's ``malloc_trim``, or None."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        trim = libc.malloc_trim
    except (OSError, AttributeError, TypeError):
        return None
    trim.argtypes = [ctypes.c_size_t]
    trim.restype = ctypes.c_int
    return trim


def release() -> None:
    """Collect Python's garbage and return the C allocator's free pages to the system."""
    gc.collect()
    trim = _trim()
    if trim is not None:
        trim(0)
