"""Discovery of installed gadget plugins (entry-point group ``tamp_tether.gadgets``)."""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any

from tamp_tether.errors import GadgetError, TampTetherError
from tamp_tether.gadgets.api import API_VERSION, Gadget

if TYPE_CHECKING:
    from tamp_tether.scenario.schema import Scenario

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


def gadget_class(name: str, file: str = "") -> type[Gadget]:
    """The class registered under ``name``.

    Args:
        name: The scenario's ``gadget.type``.
        file: The scenario file that names it (for messages).

    Raises:
        GadgetError: unknown name (listing the installed ones), a plugin that fails
            to import, or one that is not a Gadget of this API version; the message
            names ``file`` and the key ``gadget.type``.
    """
    where = f"{file}: gadget.type: " if file else "gadget.type: "
    eps = _entry_points()
    if not isinstance(name, str) or name not in eps:
        names = ", ".join(sorted(eps)) or "none (pip install plugins/balancer)"
        raise GadgetError(f"{where}unknown gadget {name!r} (installed: {names})")
    ep = eps[name]
    try:
        cls = ep.load()
    except Exception as exc:  # a broken plugin: say which, not a traceback
        raise GadgetError(f"{where}gadget plugin {name!r} ({ep.value}) failed to import: "
                          f"{type(exc).__name__}: {exc}") from None
    if not (isinstance(cls, type) and issubclass(cls, Gadget)):
        raise GadgetError(f"{where}gadget plugin {name!r} ({ep.value}) is not a tamp_tether "
                          "Gadget")
    if cls.api_version != API_VERSION:
        raise GadgetError(f"{where}gadget plugin {name!r} implements API version "
                          f"{cls.api_version}, this tamp-tether has version {API_VERSION}")
    return cls


def load_gadget(name: str, params: dict[str, Any], file: str) -> Gadget:
    """Instantiate the gadget a scenario names, validating its parameters: the one
    check of a scenario's gadget (``solve``, ``check``, the validator and the viewer
    all come here).

    Raises:
        GadgetError: see :func:`gadget_class`; or the plugin crashed on the parameters.
        ScenarioError: the plugin rejected a parameter (it names ``gadget.<key>``).
    """
    cls = gadget_class(name, file)
    try:
        return cls.from_params(params, file)
    except TampTetherError:
        raise
    except Exception as exc:  # a plugin bug that bad parameters set off: still their fault
        first = (str(exc).splitlines() or [""])[0][:200]
        raise GadgetError(f"{file}: gadget: the {name} plugin cannot use these parameters "
                          f"({type(exc).__name__}: {first})") from None


def scenario_gadget(scenario: Scenario) -> Gadget:
    """The gadget of ``scenario``, its parameters validated, exactly as ``solve``
    loads it (``load_gadget(type, params, source)``)."""
    return load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
