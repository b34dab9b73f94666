"""Strip-theory drag (eq 4.8-4.11) against brute-force strip sums computed independently here."""
import numpy as np
import pytest

from urvm_mj.hydro import box_drag, cylinder_drag

RHO = 998.0
SIZE = np.array([0.596, 0.444, 0.154])
AREA = np.array([0.061, 0.085, 0.2646])
COEF = np.array([1.07, 1.07, 1.07])
ROT = np.array([[0, 2.646, 2.093], [2.046, 0, 2.205], [2.646, 1.555, 0]])


def test_box_translational_drag_is_eq_4_8():
    nu = np.array([0.3, -0.2, 0.1, 0, 0, 0])
    f = box_drag(nu, SIZE, AREA, COEF, ROT, RHO)
    speed = np.linalg.norm(nu[:3])
    np.testing.assert_allclose(f[:3], -0.5 * RHO * AREA * COEF * nu[:3] * speed, rtol=1e-14)
    np.testing.assert_array_equal(f[3:], 0.0)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_box_rotational_drag_equals_a_strip_sum(axis):
    """Cut each swept face family into 20000 strips, sum the strip drag moments (eq 4.9)."""
    w = 0.8
    nu = np.zeros(6)
    nu[3 + axis] = w
    n = box_drag(nu, SIZE, AREA, COEF, ROT, RHO)[3:]
    expect = 0.0
    for k in range(3):
        if k == axis:
            continue
        l = 3 - axis - k
        edges = np.linspace(-SIZE[l] / 2, SIZE[l] / 2, 20001)
        s = 0.5 * (edges[1:] + edges[:-1])
        ds = np.diff(edges)
        v = w * s                                     # strip speed along the face normal
        dF = -0.5 * RHO * ROT[axis, k] * SIZE[axis] * ds * v * np.abs(v)
        expect += np.sum(s * dF)
    assert n[axis] == pytest.approx(expect, rel=1e-7)
    assert np.count_nonzero(n) == 1


def _cylinder_reference(nu, c, e, h, r, C, n=40000):
    """Midpoint strip sum of eq 4.11 (independent of the Gauss-Legendre split in the library)."""
    edges = np.linspace(-h, h, n + 1)
    l = 0.5 * (edges[1:] + edges[:-1])
    dl = np.diff(edges)
    p = c[None, :] + l[:, None] * e[None, :]
    v = nu[:3][None, :] + np.cross(nu[3:][None, :], p)
    vn = v - (v @ e)[:, None] * e[None, :]
    dF = -0.5 * RHO * C * 2 * r * np.linalg.norm(vn, axis=1)[:, None] * vn * dl[:, None]
    return np.concatenate((dF.sum(0), np.cross(p, dF).sum(0)))


def test_cylinder_drag_quadrature_error(rng):
    """The stated error bound: relative error < 1e-10 of the wrench's norm, against a Richardson-
    extrapolated midpoint strip sum (100k and 200k strips; its own error is ~1e-14)."""
    worst = 0.0
    for _ in range(60):
        nu = rng.normal(0, 1, 6)
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        c = rng.normal(0, 0.3, 3)
        f = cylinder_drag(nu, c, e, 0.149, 0.0327, 1.1, RHO)
        r1 = _cylinder_reference(nu, c, e, 0.149, 0.0327, 1.1, n=100000)
        r2 = _cylinder_reference(nu, c, e, 0.149, 0.0327, 1.1, n=200000)
        ref = (4 * r2 - r1) / 3
        worst = max(worst, np.linalg.norm(f - ref) / np.linalg.norm(ref))
    assert worst < 1e-10


def test_cylinder_drag_exact_for_rotation_about_an_axis_point():
    """Link spinning about its joint (l = -h end): |v_n| v_n is polynomial on each side of the
    zero: closed form -1/2 rho C 2r w|w| int l^2 dl (force) and int l^3 (moment)."""
    h, r, C, w = 0.149, 0.0327, 1.1, 1.7
    c = np.array([h, 0, 0])
    e = np.array([1.0, 0, 0])
    f = cylinder_drag(np.array([0, 0, 0, 0, 0, w]), c, e, h, r, C, RHO)
    L = 2 * h
    k = -0.5 * RHO * C * 2 * r * w * abs(w)
    np.testing.assert_allclose(f, [0, k * L ** 3 / 3, 0, 0, 0, k * L ** 4 / 4], rtol=1e-13, atol=1e-15)


def test_axial_flow_makes_no_drag():
    f = cylinder_drag(np.array([0.7, 0, 0, 0, 0, 0]), np.zeros(3), np.array([1.0, 0, 0]), 0.1, 0.03, 1.1, RHO)
    np.testing.assert_array_equal(f, 0.0)
