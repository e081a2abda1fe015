from importlib.metadata import EntryPoint

import numpy as np
import pytest

from tamp_tether.errors import GadgetError, ScenarioError
from tamp_tether.gadgets import Gadget, installed_gadgets, load_gadget, registry
from tamp_tether.gadgets.contract import check_gadget_contract


class FakeReel(Gadget):
    """A gadget written for the test: a fixed outlet, no tension on release."""

    name = "fake_reel"

    def __init__(self, outlet):
        self.outlet = np.asarray(outlet, float)

    @classmethod
    def from_params(cls, params, file):
        if set(params) - {"outlet"}:
            k = sorted(set(params) - {"outlet"})[0]
            raise ScenarioError(file, f"gadget.{k}", "outlet only", "an unknown key")
        if "outlet" not in params:
            raise ScenarioError(file, "gadget.outlet", "[x, y, z] [m]", "nothing")
        return cls(params["outlet"])

    def source(self, T_world_hands):
        return self.outlet.copy()


class Broken:
    pass


@pytest.fixture
def fake_registry(monkeypatch):
    real = registry._entry_points()
    fake = dict(real)
    fake["fake_reel"] = EntryPoint("fake_reel", f"{__name__}:FakeReel", registry.GROUP)
    fake["broken"] = EntryPoint("broken", "no_such_module_xyz:Thing", registry.GROUP)
    fake["not_a_gadget"] = EntryPoint("not_a_gadget", f"{__name__}:Broken", registry.GROUP)
    monkeypatch.setattr(registry, "_entry_points", lambda: fake)
    return fake


def test_fake_gadget_meets_the_contract_and_loads_by_name(fake_registry):
    check_gadget_contract(FakeReel, {"outlet": [0, 0, 2]},
                          {"gadget.outlet": {}, "gadget.colour": {"outlet": [0, 0, 2],
                                                                  "colour": 1}})
    g = load_gadget("fake_reel", {"outlet": [1, 2, 3]}, "s.yaml")
    np.testing.assert_allclose(g.source({}), [1, 2, 3])


def test_contract_check_catches_a_gadget_accepting_bad_parameters():
    with pytest.raises(AssertionError, match="were accepted"):
        check_gadget_contract(FakeReel, {"outlet": [0, 0, 2]}, {"gadget.outlet": {
            "outlet": [0, 0, 1]}})


def test_unknown_gadget_lists_the_installed_ones(fake_registry):
    with pytest.raises(GadgetError) as err:
        load_gadget("pulley9000", {}, "s.yaml")
    msg = str(err.value)
    assert "unknown gadget 'pulley9000'" in msg and "balancer" in msg and "fake_reel" in msg


def test_plugin_that_fails_to_import_is_named(fake_registry):
    with pytest.raises(GadgetError, match=r"'broken'.*failed to import"):
        load_gadget("broken", {}, "s.yaml")
    with pytest.raises(GadgetError, match="not a tamp_tether Gadget"):
        load_gadget("not_a_gadget", {}, "s.yaml")


def test_installed_gadgets_include_the_balancer_with_its_version():
    assert installed_gadgets()["balancer"].startswith("tamp-tether-balancer ")


def test_cli_unknown_gadget_is_one_line_exit_2(tmp_path):
    import subprocess
    import sys

    from conftest import WORKCELL

    p = tmp_path / "g.yaml"
    p.write_text(f"extends: {WORKCELL}\ngadget: {{type: spring9}}\n")
    r = subprocess.run([sys.executable, "-m", "tamp_tether.cli", "solve", str(p), "--method",
                        "tms", "--out", str(tmp_path / "x.json")], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 2 and "unknown gadget 'spring9'" in r.stderr
    assert "balancer" in r.stderr and len(r.stderr.strip().splitlines()) == 1
