"""urvm_mj.state: the batch forms of free_joint_to_fossen and the unit quaternion give, row for row,
the bits of the one-state forms (the closed loop's recorded series, the batched env and Plant.state
rely on it), including the identity, gimbal lock, signed zeros and quaternions far from unit norm."""
import numpy as np

from urvm_mj.state import free_joint_to_fossen, rotation_to_euler, unit_quaternion


def _states(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 7)) * rng.choice([1e-3, 1.0, 50.0], size=(n, 1))
    v = rng.normal(size=(n, 6))
    s = np.sqrt(0.5)
    special = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [s, 0, s, 0], [s, 0, -s, 0],
               [0.5, 0.5, 0.5, 0.5], [0.5, -0.5, 0.5, -0.5], [-0.0, 0.0, -0.0, 1.0], [1, -0.0, 0.0, -0.0],
               [3.0, 0, 3.0, 0], [1e-100, 0, 0, 1e-100]]
    q[:len(special), 3:7] = special
    q[:len(special), :3] = [0.0, -0.0, 1.0]
    return q, v


def test_free_joint_to_fossen_batch_rows_are_the_single_state_bits():
    q, v = _states()
    eta, nu = free_joint_to_fossen(q, v)
    for i in range(len(q)):
        e, n = free_joint_to_fossen(q[i], v[i])
        assert e.tobytes() == eta[i].tobytes() and n.tobytes() == nu[i].tobytes(), (i, q[i])
    eta3, nu3 = free_joint_to_fossen(q.reshape(4, -1, 7), v.reshape(4, -1, 6))     # any leading axes
    assert eta3.reshape(-1, 6).tobytes() == eta.tobytes() and nu3.reshape(-1, 6).tobytes() == nu.tobytes()


def test_unit_quaternion_rows_are_the_single_bits_and_unit():
    q, _ = _states(seed=1)
    u = unit_quaternion(q[:, 3:7])
    assert all(unit_quaternion(q[i, 3:7]).tobytes() == u[i].tobytes() for i in range(len(q)))
    assert np.allclose(np.linalg.norm(u, axis=1), 1.0, rtol=0, atol=4e-16)


def test_euler_batch_rows_are_the_single_bits():
    rng = np.random.default_rng(2)
    R = rng.normal(size=(500, 3, 3))
    R[0] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]       # theta = +pi/2 exactly: psi = 0 at gimbal lock
    e = rotation_to_euler(R)
    assert all(rotation_to_euler(R[i]).tobytes() == e[i].tobytes() for i in range(len(R)))
    assert e[0, 2] == 0.0 and e[0, 1] == np.pi / 2
