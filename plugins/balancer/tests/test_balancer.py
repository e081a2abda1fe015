import numpy as np
import pytest
from tamp_tether_balancer import Balancer

from tamp_tether.errors import ScenarioError
from tamp_tether.gadgets import load_gadget
from tamp_tether.gadgets.contract import check_gadget_contract

GOOD = {"anchor": [0.7, 0.0, 1.8], "tension": 12.0}


def test_balancer_meets_the_gadget_contract():
    g = check_gadget_contract(Balancer, GOOD, {
        "gadget.anchor": {"tension": 5.0},
        "gadget.tension": {"anchor": [0, 0, 2], "tension": -1},
        "gadget.spring": {"anchor": [0, 0, 2], "spring": 3},
    })
    assert g.tension_on_release  # the reel pulls an unheld tool


def test_balancer_is_registered_under_its_name():
    g = load_gadget("balancer", GOOD, "s.yaml")
    assert isinstance(g, Balancer)
    np.testing.assert_allclose(g.source({}), [0.7, 0.0, 1.8])


@pytest.mark.parametrize("anchor", [[0, 0], "up", [0, 0, float("nan")], [0, True, 1]])
def test_bad_anchor_names_the_key(anchor):
    with pytest.raises(ScenarioError) as err:
        Balancer.from_params({"anchor": anchor}, "s.yaml")
    assert err.value.key == "gadget.anchor" and "3 numbers" in str(err.value)
