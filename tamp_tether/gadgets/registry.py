"""Discovery of installed gadget plugins (entry-point group ``tamp_tether.gadgets``)."""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any

from tamp_tether.errors import GadgetError
from tamp_tether.gadgets.api import API_VERSION, Gadget

GROUP = "tamp_tether.gadgets"


def _entry_points() -> dict[str, Any]:
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def installed_gadgets() -> dict[str, str]:
    """Installed gadget names -> distribution versions."""
    out = {}
    for name, ep in sorted(_entry_points().items()):
        dist = getattr(ep, "dist", None)
        out[name] = f"{dist.name} {dist.version}" if dist is not None else "?"
    return out


def gadget_class(name: str) -> type[Gadget]:
    """The class registered under ``name``.

    Raises:
        GadgetError: unknown name (listing the installed ones), a plugin that fails
            to import, or one that is not a Gadget of this API version.
    """
    eps = _entry_points()
    if name not in eps:
        names = ", ".join(sorted(eps)) or "none"
        raise GadgetError(f"unknown gadget {name!r} (installed: {names})")
    ep = eps[name]
    try:
        cls = ep.load()
    except Exception as exc:  # a broken plugin: say which, not a traceback
        raise GadgetError(f"gadget plugin {name!r} ({ep.value}) failed to import: "
                          f"{type(exc).__name__}: {exc}") from None
    if not (isinstance(cls, type) and issubclass(cls, Gadget)):
        raise GadgetError(f"gadget plugin {name!r} ({ep.value}) is not a tamp_tether Gadget")
    if cls.api_version != API_VERSION:
        raise GadgetError(f"gadget plugin {name!r} implements API version {cls.api_version}, "
                          f"this tamp-tether has version {API_VERSION}")
    return cls


def load_gadget(name: str, params: dict[str, Any], file: str) -> Gadget:
    """Instantiate the gadget a scenario names, validating its parameters."""
    return gadget_class(name).from_params(params, file)
