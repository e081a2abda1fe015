"""Gadget plugins: the interface (api) and their discovery (registry)."""

from tamp_tether.gadgets.api import API_VERSION, CableShape, Gadget, GadgetCommand, ViewerShape
from tamp_tether.gadgets.registry import installed_gadgets, load_gadget

__all__ = ["API_VERSION", "CableShape", "Gadget", "GadgetCommand", "ViewerShape",
           "installed_gadgets", "load_gadget"]
