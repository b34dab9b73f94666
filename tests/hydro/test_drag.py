"""Strip-theory drag (eq 4.8-4.11) against brute-force strip sums computed independently here."""
import numpy as np
import pytest

from urvm_mj.hydro import box_drag, cylinder_drag
from urvm_mj.hydro.drag import cylinder_moments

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


def _split_gauss_legendre(nu, c, e, h, r, C, points=16):
    """The previous law, kept as an independent check: ``points``-point Gauss-Legendre on two pieces
    split at the point of least normal speed (at the middle when it lies outside)."""
    x, w = np.polynomial.legendre.leggauss(points)
    a = nu[:3] + np.cross(nu[3:], c)
    b = np.cross(nu[3:], e)
    alpha, beta = a - (a @ e) * e, b - (b @ e) * e
    bb = beta @ beta
    ls = -(alpha @ beta) / bb if bb > 0 else 0.0
    ls = ls if -h < ls < h else 0.0
    force, first = np.zeros(3), np.zeros(3)
    for lo, hi in ((-h, ls), (ls, h)):
        half = 0.5 * (hi - lo)
        l = lo + half + half * x
        vn = alpha[None, :] + l[:, None] * beta[None, :]
        dF = -0.5 * RHO * C * 2 * r * np.linalg.norm(vn, axis=1)[:, None] * vn * (half * w)[:, None]
        force += dF.sum(0)
        first += l @ dF
    return np.concatenate((force, np.cross(c, force) + np.cross(e, first)))


def test_cylinder_drag_equals_the_split_gauss_legendre_quadrature(rng):
    """Against the 16-point split quadrature the law used before the closed form (its own error is
    below 1e-11 at such states; it grows to ~1e-7 when rotation and translation differ by 1e4)."""
    worst = 0.0
    for _ in range(300):
        nu = rng.normal(0, 1, 6)
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        c = rng.normal(0, 0.3, 3)
        f = cylinder_drag(nu, c, e, 0.149, 0.0327, 1.1, RHO)
        ref = _split_gauss_legendre(nu, c, e, 0.149, 0.0327, 1.1)
        worst = max(worst, np.linalg.norm(f - ref) / np.linalg.norm(ref))
    assert worst < 1e-10


def _graded_moments(bb, lmin, d2, h):
    """S_p = int l^p sqrt(bb (l - l*)^2 + d2) dl in long double by 40-point Gauss-Legendre on pieces
    split at l* and graded geometrically away from it (1, 4, 16, ... times the branch points'
    distance sqrt(d2/bb)): independent of the closed form and of the library's quadrature."""
    L = np.longdouble
    x, w = (v.astype(L) for v in np.polynomial.legendre.leggauss(40))
    dist = np.sqrt(d2 / bb) if bb > 0 else 2 * h
    cuts = {-h, h}
    for sign in (-1, 1):
        step = max(dist, 1e-300)
        while step < 4 * h:
            cuts.add(lmin + sign * step)
            step *= 4
    cuts.add(lmin)
    cuts = sorted(v for v in cuts if -h <= v <= h)
    out = np.zeros(3, dtype=L)
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        half, mid = (L(hi) - L(lo)) / 2, (L(hi) + L(lo)) / 2
        l = mid + half * x
        t = l - L(lmin)
        dn = np.sqrt(L(bb) * t * t + L(d2)) * w * half
        out += [dn.sum(), (l * dn).sum(), (l * l * dn).sum()]
    return out


@pytest.mark.parametrize("where", ["on the link", "near the link", "far from the link"])
def test_cylinder_moments_match_a_graded_extended_precision_quadrature(rng, where):
    """Each method of cylinder_moments (the closed form where the integrand's branch points are near
    the link, 16/8/4/2-point Gauss-Legendre farther away) to ~1e-14 of S_0 (S_1, S_2 scaled by h, h^2),
    including points of least speed within 1e-9 h of the axis line (a kink in |v_n|)."""
    h = 0.149
    span = {"on the link": (0.0, 1.0), "near the link": (1.0, 12.0), "far from the link": (12.0, 1e6)}[where]
    worst = 0.0
    for _ in range(400):
        beta = rng.normal(size=3) * 10 ** rng.uniform(-4, 2)
        u = rng.normal(size=3)
        u -= (u @ beta) / (beta @ beta) * beta
        u /= np.linalg.norm(u)
        ls = rng.choice([-1, 1]) * h * rng.uniform(*span)
        dist = h * (10 ** rng.uniform(-9, 0) if where == "on the link" else rng.uniform(*span))
        alpha = -ls * beta + u * dist * np.linalg.norm(beta)
        s = cylinder_moments(alpha, beta, h)
        bb = beta @ beta
        lmin = -(alpha @ beta) / bb
        perp = alpha + lmin * beta
        ref = _graded_moments(bb, lmin, perp @ perp, h)
        err = [abs(s[p] - ref[p]) / (abs(ref[0]) * h ** p) for p in range(3)]
        worst = max(worst, float(max(err)))
    assert worst < 5e-14


def test_cylinder_drag_is_exact_for_pure_translation():
    """beta = 0: |v_n| is constant along the link, int l dF = 0 on the symmetric span."""
    h, r, C = 0.149, 0.0327, 1.1
    e = np.array([0.0, 0.6, 0.8])
    nu = np.array([0.3, -0.4, 0.3, 0, 0, 0])
    vn = nu[:3] - (nu[:3] @ e) * e
    f = cylinder_drag(nu, np.zeros(3), e, h, r, C, RHO)
    np.testing.assert_allclose(f[:3], -0.5 * RHO * C * 2 * r * 2 * h * np.linalg.norm(vn) * vn, rtol=1e-14)
    np.testing.assert_allclose(f[3:], 0.0, atol=1e-15 * np.linalg.norm(f[:3]))


def test_cylinder_drag_stays_finite_wherever_the_strip_force_is_representable():
    """|v_n| v_n is of order |nu|^2: up to |nu| ~ 1e150 the wrench is finite (the closed form divides
    by |beta|^2 before it multiplies, so no intermediate |v|^3 overflows) and scales as |nu|^2."""
    center, axis = np.array([0.149, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    nu = np.array([0.3, -0.2, 0.1, 0.4, -0.7, 1.0])
    base = cylinder_drag(nu, center, axis, 0.149, 0.0327, 1.0, 998.0)
    for scale in (1e50, 1e100, 1e150):
        w = cylinder_drag(scale * nu, center, axis, 0.149, 0.0327, 1.0, 998.0)
        assert np.all(np.isfinite(w)), scale
        np.testing.assert_allclose(w / scale**2, base, rtol=1e-12, atol=0)
