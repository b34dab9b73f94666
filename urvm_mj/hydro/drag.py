"""Quadratic pressure drag by strip theory (thesis eq 4.8-4.11). Friction drag is neglected.

Vehicle (box, eq 4.8-4.10)
    translation: f_j = -1/2 rho A_j C_j v_r,j |v_r|          (j = x, y, z; eq 4.8)
    rotation about axis j: strips on the faces whose normal is axis k, at distance s
    along the third axis l, move with |w_j s| along k; integrating their drag,
        n_j = -1/2 rho sum_k C_jk D_j w_j|w_j| * 2 int_0^{D_l/2} s^3 ds
            = -1/2 rho sum_k C_jk D_j D_l^4 / 32 * w_j|w_j|        (eq 4.9)
    (D = box edge lengths). The strip integral is a cubic, so it is evaluated exactly.

Link (cylinder, eq 4.11)
    the normal relative velocity along the axis is v_n(l) = alpha + l beta (affine in l);
    the integrand |v_n| v_n is smooth except where |v_n| is smallest, at l* = -alpha.beta/|beta|^2,
    so the interval is split there and each piece gets CYLINDER_GAUSS_POINTS-point
    Gauss-Legendre quadrature. Exact when alpha and beta are parallel (pure rotation about a
    point on the axis, or pure translation); otherwise the worst relative error measured over
    random states is 7e-12 (1.8e-7 with 8 points)
    (measured against adaptive quadrature in tests/hydro/test_drag.py).
"""
import numpy as np

from ..spatial3 import cross

CYLINDER_GAUSS_POINTS = 16
_GL_X, _GL_W = np.polynomial.legendre.leggauss(CYLINDER_GAUSS_POINTS)


def box_drag(nu_r, size, area, coef, rot_coef, rho):
    """Drag wrench on a box (eq 4.8-4.10), body frame at the box centre.

    nu_r: [u v w p q r] relative to the water; size: edge lengths (L, W, H) along x y z;
    area: frontal areas (A_x, A_y, A_z); coef: C_x, C_y, C_z; rot_coef: 3x3, row j =
    rotation about axis j, column k = faces with normal k (diagonal unused).
    """
    v, w = nu_r[:3], nu_r[3:]
    speed = np.sqrt(v @ v)
    force = -0.5 * rho * np.asarray(area) * np.asarray(coef) * v * speed
    D = np.asarray(size, dtype=float)
    C = np.asarray(rot_coef, dtype=float)
    moment = np.zeros(3)
    for j in range(3):
        for k in range(3):
            if k == j:
                continue
            l = 3 - j - k
            moment[j] -= 0.5 * rho * C[j, k] * D[j] * D[l] ** 4 / 32.0 * w[j] * abs(w[j])
    return np.concatenate((force, moment))


def cylinder_drag(nu_r, center, axis, half_length, radius, coef, rho):
    """Normal-flow drag wrench on a cylinder (eq 4.11), about the body frame origin.

    The cylinder's axis ``axis`` (unit vector, body frame) passes through ``center``;
    it spans l in [-half_length, half_length]. Strip at l: velocity v_r + w x (center + l axis),
    normal part v_n, force per length -1/2 rho C (2 r) |v_n| v_n, moment (center + l axis) x dF.
    """
    v, w = nu_r[:3], nu_r[3:]
    e = np.asarray(axis, dtype=float)
    c = np.asarray(center, dtype=float)
    a = v + cross(w, c)
    b = cross(w, e)
    alpha = a - (a @ e) * e
    beta = b - (b @ e) * e
    bb = beta @ beta
    h = half_length
    # Always two pieces (split at l* when it lies inside, else at the middle): one vectorised pass.
    ls = -(alpha @ beta) / bb if bb > 0.0 else 0.0
    if not -h < ls < h:
        ls = 0.0
    lo = np.array((-h, ls))
    half = 0.5 * (np.array((ls, h)) - lo)
    l = ((lo + half)[:, None] + half[:, None] * _GL_X[None, :]).ravel()
    wts = (half[:, None] * _GL_W[None, :]).ravel()
    vn = alpha[None, :] + l[:, None] * beta[None, :]
    dens = np.sqrt((vn * vn).sum(axis=1)) * wts
    f_l = vn * dens[:, None]
    k = -0.5 * rho * coef * 2.0 * radius
    force = k * f_l.sum(axis=0)
    first = k * (l @ f_l)       # int l dF, for the moment
    moment = cross(c, force) + cross(e, first)
    return np.concatenate((force, moment))
