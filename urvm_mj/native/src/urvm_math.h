/* urvm_math.h: the small math every unit of the library shares, as static inline functions on plain
 * doubles (no state, no allocation): 3- and 6-vectors, row-major 3x3 / 6x6 / general products,
 * spatial transforms and cross products in Fossen order (linear first, as urvm_mj.model.spatial),
 * LU with partial pivoting, rotations (thesis eq 2.1-2.3) and angle wrapping.
 *
 * Each product sums left to right from 0 (s = 0; s += a b), which is the order numpy's small matmul
 * takes and the order the compiled = Python tests were validated with: keep it when editing.
 * Append new helpers before the final #endif. */
#ifndef URVM_MATH_H
#define URVM_MATH_H

#include <math.h>
#include <string.h>

#define URVM_PI 3.141592653589793   /* numpy.pi */

/* ---- 3-vectors and 3x3 (row-major) -------------------------------------------------------------- */
static inline void cross3(double r[3], const double a[3], const double b[3]) {
  double x = a[1]*b[2] - a[2]*b[1], y = a[2]*b[0] - a[0]*b[2], z = a[0]*b[1] - a[1]*b[0];
  r[0] = x; r[1] = y; r[2] = z;
}
static inline double dot3(const double a[3], const double b[3]) { return a[0]*b[0] + a[1]*b[1] + a[2]*b[2]; }
static inline double dot6(const double a[6], const double b[6]) {
  return a[0]*b[0] + a[1]*b[1] + a[2]*b[2] + a[3]*b[3] + a[4]*b[4] + a[5]*b[5];
}
/* r = A v */
static inline void mat3_vec(double r[3], const double A[9], const double v[3]) {
  double x = A[0]*v[0] + A[1]*v[1] + A[2]*v[2], y = A[3]*v[0] + A[4]*v[1] + A[5]*v[2];
  double z = A[6]*v[0] + A[7]*v[1] + A[8]*v[2];
  r[0] = x; r[1] = y; r[2] = z;
}
/* r = A^T v */
static inline void mat3T_vec(double r[3], const double A[9], const double v[3]) {
  double x = A[0]*v[0] + A[3]*v[1] + A[6]*v[2], y = A[1]*v[0] + A[4]*v[1] + A[7]*v[2];
  double z = A[2]*v[0] + A[5]*v[1] + A[8]*v[2];
  r[0] = x; r[1] = y; r[2] = z;
}

/* ---- 6x6 and general (row-major) ---------------------------------------------------------------- */
/* r = A v, A 6x6 (r must not alias v) */
static inline void mat6_vec(double r[6], const double* A, const double v[6]) {
  for (int i = 0; i < 6; i++) r[i] = dot6(A + 6*i, v);
}
/* r (rows) = A x, A rows x cols (r must not alias x) */
static inline void mat_vec(double* r, const double* A, const double* x, int rows, int cols) {
  for (int i = 0; i < rows; i++) {
    double s = 0;
    for (int j = 0; j < cols; j++) s += A[cols*i + j]*x[j];
    r[i] = s;
  }
}
/* r (cols) = A^T x, A rows x cols (r must not alias x) */
static inline void matT_vec(double* r, const double* A, const double* x, int rows, int cols) {
  for (int j = 0; j < cols; j++) r[j] = 0;
  for (int i = 0; i < rows; i++)
    for (int j = 0; j < cols; j++) r[j] += A[cols*i + j]*x[i];
}
static inline double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* ---- spatial algebra (Fossen order: [linear; angular]) ------------------------------------------ */
/* X v for X = [[E, -E p~], [0, E]] (spatial.motion_transform): [E (v_l - p x w); E w] */
static inline void x_motion(double r[6], const double E[9], const double p[3], const double v[6]) {
  double pw[3], t[3];
  cross3(pw, p, v + 3);
  t[0] = v[0] - pw[0]; t[1] = v[1] - pw[1]; t[2] = v[2] - pw[2];
  mat3_vec(r + 3, E, v + 3);
  mat3_vec(r, E, t);
}
/* X^T f: [E^T f_l; p x (E^T f_l) + E^T f_a] (a force at the child referred to the parent) */
static inline void xt_force(double r[6], const double E[9], const double p[3], const double f[6]) {
  double fl[3], fa[3], pf[3];
  mat3T_vec(fl, E, f);
  mat3T_vec(fa, E, f + 3);
  cross3(pf, p, fl);
  r[0] = fl[0]; r[1] = fl[1]; r[2] = fl[2];
  r[3] = pf[0] + fa[0]; r[4] = pf[1] + fa[1]; r[5] = pf[2] + fa[2];
}
/* out += X^T A X (eq 5.15), X = [[E, -E p~], [0, E]], A 6x6 row-major */
static inline void add_xtax(double* out, const double E[9], const double p[3], const double* A) {
  double X[36] = {0}, AX[36];
  for (int i = 0; i < 3; i++) {
    const double* e = E + 3*i;
    for (int j = 0; j < 3; j++) {
      X[6*i + j] = e[j];
      X[6*(i + 3) + 3 + j] = e[j];
    }
    X[6*i + 3] = -(e[1]*p[2] - e[2]*p[1]);   /* -E p~ */
    X[6*i + 4] = -(e[2]*p[0] - e[0]*p[2]);
    X[6*i + 5] = -(e[0]*p[1] - e[1]*p[0]);
  }
  /* X[k][j] = 0 for k >= 3, j < 3 (the zero block): those products are skipped */
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) {
      double s = 0;
      for (int k = 0, kn = j < 3 ? 3 : 6; k < kn; k++) s += A[6*i + k]*X[6*k + j];
      AX[6*i + j] = s;
    }
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) {
      double s = 0;
      for (int k = 0, kn = i < 3 ? 3 : 6; k < kn; k++) s += X[6*k + i]*AX[6*k + j];
      out[6*i + j] += s;
    }
}
/* crm(v) m = [w x m_l + v_l x m_w; w x m_w] (the motion cross product) */
static inline void crm(double r[6], const double v[6], const double m[6]) {
  double a[3], b[3];
  cross3(a, v + 3, m);
  cross3(b, v, m + 3);
  cross3(r + 3, v + 3, m + 3);
  for (int k = 0; k < 3; k++) r[k] = a[k] + b[k];
}
/* crf(v) f = -crm(v)^T f = [w x f_l; v_l x f_l + w x f_a] (the force cross product) */
static inline void crf(double r[6], const double v[6], const double f[6]) {
  double a[3], b[3];
  cross3(r, v + 3, f);
  cross3(a, v, f);
  cross3(b, v + 3, f + 3);
  for (int k = 0; k < 3; k++) r[3 + k] = a[k] + b[k];
}

/* ---- LU with partial pivoting (LAPACK getrf's choice of pivot) ---------------------------------- */
/* The n x n row-major A in place. Returns 0, or 1 when a pivot is exactly zero (where numpy raises
 * LinAlgError "Singular matrix"). */
static inline int lu_factor(double* A, int* piv, int n) {
  for (int k = 0; k < n; k++) {
    int best = k;
    double bv = fabs(A[n*k + k]);
    for (int i = k + 1; i < n; i++)
      if (fabs(A[n*i + k]) > bv) { bv = fabs(A[n*i + k]); best = i; }
    piv[k] = best;
    if (best != k)
      for (int j = 0; j < n; j++) { double t = A[n*k + j]; A[n*k + j] = A[n*best + j]; A[n*best + j] = t; }
    if (A[n*k + k] == 0.0) return 1;
    for (int i = k + 1; i < n; i++) {
      double l = A[n*i + k] /= A[n*k + k];
      for (int j = k + 1; j < n; j++) A[n*i + j] -= l*A[n*k + j];
    }
  }
  return 0;
}
/* b = A^-1 b from lu_factor's LU and pivots */
static inline void lu_solve(const double* LU, const int* piv, int n, double* b) {
  for (int k = 0; k < n; k++)
    if (piv[k] != k) { double t = b[k]; b[k] = b[piv[k]]; b[piv[k]] = t; }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < i; j++) b[i] -= LU[n*i + j]*b[j];
  for (int i = n - 1; i >= 0; i--) {
    for (int j = i + 1; j < n; j++) b[i] -= LU[n*i + j]*b[j];
    b[i] /= LU[n*i + i];
  }
}
/* x = A^-1 b (A kept); scratch: n*n doubles, piv n ints. 1 if singular. */
static inline int lu_solve_copy(const double* A, const double* b, double* x, int n, double* scratch, int* piv) {
  if (n <= 0) return n < 0;
  memcpy(scratch, A, sizeof(double)*(size_t)n*n);
  if (lu_factor(scratch, piv, n)) return 1;
  memcpy(x, b, sizeof(double)*(size_t)n);
  lu_solve(scratch, piv, n, x);
  return 0;
}
/* Ainv = A^-1 (n <= 64) column by column; scratch: n*n doubles, piv n ints. 1 if singular. */
static inline int lu_inverse(const double* A, double* Ainv, int n, double* scratch, int* piv) {
  if (n < 0 || n > 64) return 1;
  memcpy(scratch, A, sizeof(double)*(size_t)n*n);
  if (lu_factor(scratch, piv, n)) return 1;
  double col[64];
  for (int j = 0; j < n; j++) {
    for (int i = 0; i < n; i++) col[i] = (i == j);
    lu_solve(scratch, piv, n, col);
    for (int i = 0; i < n; i++) Ainv[n*i + j] = col[i];
  }
  return 0;
}

/* ---- rotations and angles ----------------------------------------------------------------------- */
/* R = Rz(psi) Ry(theta) Rx(phi), body to world (eq 2.1-2.3; urvm_mj.state.euler_to_rotation) */
static inline void euler_to_rotation(double R[9], const double rpy[3]) {
  double cf = cos(rpy[0]), sf = sin(rpy[0]), ct = cos(rpy[1]), st = sin(rpy[1]);
  double cp = cos(rpy[2]), sp = sin(rpy[2]);
  R[0] = cp*ct; R[1] = -sp*cf + cp*st*sf; R[2] = sp*sf + cp*st*cf;
  R[3] = sp*ct; R[4] = cp*cf + sp*st*sf;  R[5] = -cp*sf + sp*st*cf;
  R[6] = -st;   R[7] = ct*sf;             R[8] = ct*cf;
}
/* [w; x; y; z] of a rotation matrix by Shepperd's method, w >= 0 (spatial.quat_of_rotation) */
static inline void quat_of_rotation(double qo[4], const double* R) {
  double tr = R[0] + R[4] + R[8];
  double cand[4] = {tr, R[0], R[4], R[8]};
  int k = 0;
  for (int j = 1; j < 4; j++) if (cand[j] > cand[k]) k = j;
  double q[4];
  if (k == 0) {
    double w = 0.5*sqrt(1.0 + tr);
    q[0] = w; q[1] = (R[7] - R[5])/(4*w); q[2] = (R[2] - R[6])/(4*w); q[3] = (R[3] - R[1])/(4*w);
  } else if (k == 1) {
    double x = 0.5*sqrt(1.0 + 2*R[0] - tr);
    q[0] = (R[7] - R[5])/(4*x); q[1] = x; q[2] = (R[1] + R[3])/(4*x); q[3] = (R[2] + R[6])/(4*x);
  } else if (k == 2) {
    double y = 0.5*sqrt(1.0 + 2*R[4] - tr);
    q[0] = (R[2] - R[6])/(4*y); q[1] = (R[1] + R[3])/(4*y); q[2] = y; q[3] = (R[5] + R[7])/(4*y);
  } else {
    double z = 0.5*sqrt(1.0 + 2*R[8] - tr);
    q[0] = (R[3] - R[1])/(4*z); q[1] = (R[2] + R[6])/(4*z); q[2] = (R[5] + R[7])/(4*z); q[3] = z;
  }
  double nrm = sqrt(q[0]*q[0] + q[1]*q[1] + q[2]*q[2] + q[3]*q[3]);
  double sg = q[0] >= 0 ? 1.0 : -1.0;
  for (int j = 0; j < 4; j++) qo[j] = q[j]/nrm*sg;
}
/* numpy.mod(a, b) for doubles (npy_divmod's remainder: the sign of b, +-0 as b's) */
static inline double py_mod(double a, double b) {
  double mod = fmod(a, b);
  if (!b) return mod;
  if (mod) {
    if ((b < 0) != (mod < 0)) mod += b;
  } else {
    mod = copysign(0.0, b);
  }
  return mod;
}
/* (d + pi) mod 2 pi - pi with numpy.mod's semantics (urvm_mj.state.wrap_angle) */
static inline double wrap_angle(double d) { return py_mod(d + URVM_PI, 2.0*URVM_PI) - URVM_PI; }

/* a wrench [f; m] about point a, about point b instead (same frame): [f; m + s x f], s = a - b */
static inline void wrench_shift(double r[6], const double w[6], const double s[3]) {
  double sf[3];
  cross3(sf, s, w);
  r[0] = w[0]; r[1] = w[1]; r[2] = w[2];
  r[3] = w[3] + sf[0]; r[4] = w[4] + sf[1]; r[5] = w[5] + sf[2];
}

#endif /* URVM_MATH_H */
