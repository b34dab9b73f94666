"""Model/Data separation: a Data workspace carries nothing from one call to the next, and a Model
is never changed by the algorithms."""
import numpy as np
import pytest
from model_helpers import random_inputs, random_state

from urvm_mj.model import URVM, Data, Model, aba, crba, dense_forward_dynamics, rnea

FIELDS = ("nu_dot", "qdd", "omega_dot", "ua_dot", "coupling_wrench", "I0", "beta0", "thrust")


@pytest.mark.parametrize("fixed", [False, True])
def test_a_used_workspace_gives_the_fresh_workspace_result_bit_for_bit(fixed):
    model = Model(URVM.serial_chain(4, joint_types=["revolute", "prismatic"] * 2), fixed_base=fixed)
    before = [I.copy() for I in model.IH], [S.copy() for S in model.S[1:]]
    rng = np.random.default_rng(30)
    used = Data(model)
    for _ in range(5):
        s = random_state(rng, 4, 4, fixed_base=fixed)
        tau, volt, wrench, cur = random_inputs(rng, 4, 4)
        # dirty the workspace with other calls at other states first
        other = random_state(rng, 4, 4, fixed_base=fixed)
        rnea(model, used, other, rng.normal(size=6), rng.normal(size=4), current=cur)
        rnea(model, used, other, rng.normal(size=6), rng.normal(size=4), base_only_reaction=True)
        dense_forward_dynamics(model, used, other, tau=tau, voltage=volt)
        crba(model, used, other)
        aba(model, used, other, tau=-tau, ee_wrench=rng.normal(size=6))
        a = aba(model, used, s, tau=tau, voltage=volt, wrench=None if fixed else wrench, current=cur)
        b = aba(model, Data(model), s, tau=tau, voltage=volt, wrench=None if fixed else wrench, current=cur)
        for f in FIELDS:
            assert np.array_equal(getattr(a, f), getattr(b, f)), f
    for x, y in zip(before[0] + before[1], model.IH + model.S[1:]):
        assert np.array_equal(x, y)


def test_results_are_not_views_of_the_workspace():
    """A result kept by the caller does not change when the workspace is reused."""
    model = Model(URVM.thesis())
    data = Data(model)
    rng = np.random.default_rng(31)
    s1, s2 = random_state(rng, 3, 4), random_state(rng, 3, 4)
    first = aba(model, data, s1, tau=[1, 0, 0])
    kept = {f: np.array(getattr(first, f)) for f in FIELDS}
    aba(model, data, s2, tau=[0, 1, 0])
    for f in FIELDS:
        assert np.array_equal(getattr(first, f), kept[f]), f


def test_data_of_another_model_is_refused():
    small, big = Model(URVM.serial_chain(2)), Model(URVM.serial_chain(3))
    with pytest.raises(ValueError, match="data has 3 bodies, the model 4: use Data"):
        aba(big, Data(small), random_state(np.random.default_rng(32), 3, 4))
