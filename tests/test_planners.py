"""The planner registry and its contract: every registered planner passes check_planner;
a duplicate name is refused; a user's planner is checked the same way."""

import numpy as np
import pytest

from apfcc2d.planners import (
    PlannerCheckError,
    PlannerOutput,
    check_planner,
    get_planner,
    planner_names,
    register_planner,
)
from apfcc2d.planners import contract as planner_base


@pytest.mark.parametrize("name", planner_names())
def test_every_registered_planner_keeps_the_contract(name):
    check_planner(name)


def test_a_duplicate_name_is_refused_unless_replaced():
    info = get_planner("apf")
    with pytest.raises(ValueError, match="already registered"):
        register_planner("apf", info.fn, info.params, info.doc)
    assert get_planner("apf") is info
    try:
        register_planner("apf", info.fn, info.params, "again", replace=True)
        assert get_planner("apf").doc == "again"
    finally:
        planner_base._REGISTRY["apf"] = info


@pytest.fixture
def user_planner():
    names = []

    def add(name, fn):
        register_planner(name, fn)
        names.append(name)

    yield add
    for n in names:
        planner_base._REGISTRY.pop(n)


def test_a_user_planner_that_breaks_the_contract_is_named(user_planner):
    def nan_planner(inp, p):
        out = PlannerOutput.zeros(inp.n)
        out.command[:] = np.nan
        return out

    def random_planner(inp, p):
        out = PlannerOutput.zeros(inp.n)
        out.command = np.random.default_rng().normal(size=(inp.n, 2))
        return out

    def stopped(inp, p):
        return PlannerOutput.zeros(inp.n)

    user_planner("t_nan", nan_planner)
    user_planner("t_random", random_planner)
    user_planner("t_stop", stopped)
    with pytest.raises(PlannerCheckError, match="command must be finite"):
        check_planner("t_nan")
    with pytest.raises(PlannerCheckError, match="same output"):
        check_planner("t_random")
    check_planner("t_stop")
