/* urvm_control: one update of the station-keeping controller in C (thesis ch. 6), the compiled twin
 * of urvm_mj/control (station_keeper.py, smc.py, allocation.py, thruster_control.py,
 * newton_euler.py) and of the controller's own model (urvm_mj/model: kinematics, aba, rnea).
 * The Python code is the readable reference and the oracle of tests/control/test_native_controller.py;
 * the comments here name the equations, the Python docstrings explain them.
 *
 * Everything comes from urvm_mj/control/native.py as flat double arrays (no parsing here): the
 * model (urvm_mj.model.Model of the estimated description, packed per body, record layout M_* below)
 * and the controller (gains, allocation tables, thruster parameters, layout C_* below). One update:
 *
 *   e      = [R^T (p - p_d), wrap(Theta - Theta_d)]                      pose error (eq 6.12)
 *   f_hat  = nu_dot of the ABA at zero control (eq 5.1-5.33, 6.9)  or  the Newton-Euler comparator
 *   a_c, s, k per DOF (eq 6.12, 6.35, 6.39); wrench = b_hat^-1 a_c  or  [B]_CC^-1 a_c
 *   thrusts = allocation (even split / pinv with limits and redistribution, eq 4.46)
 *   u_a observer (eq 6.40, RK4 over the held period), Omega_d = g1^-1 (eq 6.43, Illinois bracketing
 *   as thrust_inverse), v_a (eq 6.44-6.45), clip; all behind the zero-order hold of StationKeeper.
 *
 * Spatial vectors in Fossen order (linear first), as urvm_mj.model.spatial. No global mutable state:
 * a controller is one heap block; calls on different controllers may run in parallel.
 */
#define _POSIX_C_SOURCE 200809L   /* clock_gettime under -std=c11 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define CTL_ABI 1
static const double PI = 3.141592653589793;   /* numpy.pi */

/* ---- model record layout (per body; body 0 = vehicle), mirrored by control/native.py ---------- */
enum {
  M_PARENT = 0, M_JTYPE = 1,          /* jtype: 0 vehicle, 1 revolute, 2 prismatic */
  M_S = 2,                            /* motion subspace (6) */
  M_R0T = 8, M_KR0T = 17, M_KKR0T = 26,   /* E(q) = R0T - sin q KR0T + (1 - cos q) KKR0T */
  M_PTREE = 35, M_HASANCHOR = 38, M_ANCHOR = 39, M_R0A = 42, M_R0S = 45,
  M_I = 48, M_IH = 84,
  M_HYDRO = 120, M_MA = 121, M_DISP = 157, M_CB = 158,
  M_DRAG = 161,                       /* 0 none, 1 box, 2 cylinder */
  M_DRAGP = 162,                      /* box: size 3, area 3, coef 3, rot_coef 9; cyl: center 3, axis 3, hl, r, coef */
  M_REC = 180
};
/* model header */
enum { MH_ABI = 0, MH_NB = 1, MH_CORIOLIS = 2, MH_RHO = 3, MH_G = 4, MH_COM0 = 7, MH_NGAUSS = 10,
       MH_GAUSS = 11 /* x[ng], w[ng], then the body records */ };

typedef struct {
  int nb, n, coriolis, ng, com_at_origin;
  double rho, g[3], com0[3];
  const double* gx;
  const double* gw;
  const double* rec;                  /* nb records of M_REC */
  /* workspace (per body) */
  double *E, *P, *v, *c, *G, *p, *IA, *pA, *U, *D, *u, *a, *f;
} Model;

#define REC(m, i) ((m)->rec + (size_t)(i)*M_REC)

/* ---- small linear algebra --------------------------------------------------------------------- */
static inline void cross3(double r[3], const double a[3], const double b[3]) {
  double x = a[1]*b[2] - a[2]*b[1], y = a[2]*b[0] - a[0]*b[2], z = a[0]*b[1] - a[1]*b[0];
  r[0] = x; r[1] = y; r[2] = z;
}
static inline double dot3(const double a[3], const double b[3]) { return a[0]*b[0] + a[1]*b[1] + a[2]*b[2]; }
static inline double dot6(const double a[6], const double b[6]) {
  return a[0]*b[0] + a[1]*b[1] + a[2]*b[2] + a[3]*b[3] + a[4]*b[4] + a[5]*b[5];
}
static inline void mat3_vec(double r[3], const double A[9], const double v[3]) {
  double x = A[0]*v[0] + A[1]*v[1] + A[2]*v[2], y = A[3]*v[0] + A[4]*v[1] + A[5]*v[2];
  double z = A[6]*v[0] + A[7]*v[1] + A[8]*v[2];
  r[0] = x; r[1] = y; r[2] = z;
}
static inline void mat3T_vec(double r[3], const double A[9], const double v[3]) {
  double x = A[0]*v[0] + A[3]*v[1] + A[6]*v[2], y = A[1]*v[0] + A[4]*v[1] + A[7]*v[2];
  double z = A[2]*v[0] + A[5]*v[1] + A[8]*v[2];
  r[0] = x; r[1] = y; r[2] = z;
}
static inline void mat6_vec(double r[6], const double* A, const double v[6]) {
  for (int i = 0; i < 6; i++) r[i] = dot6(A + 6*i, v);
}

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
static void add_xtax(double* out, const double E[9], const double p[3], const double* A) {
  double X[36] = {0}, AX[36];
  double Ep[9];   /* -E p~ */
  for (int i = 0; i < 3; i++) {
    const double* e = E + 3*i;
    Ep[3*i + 0] = -(e[1]*p[2] - e[2]*p[1]);
    Ep[3*i + 1] = -(e[2]*p[0] - e[0]*p[2]);
    Ep[3*i + 2] = -(e[0]*p[1] - e[1]*p[0]);
    for (int j = 0; j < 3; j++) {
      X[6*i + j] = e[j];
      X[6*i + 3 + j] = Ep[3*i + j];
      X[6*(i + 3) + 3 + j] = e[j];
    }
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

/* lu_factor, lu_solve and euler_to_rotation also serve urvm_centralized.c (hidden: not exported) */
/* LU with partial pivoting (LAPACK getrf's choice of pivot) of the n x n row-major A, in place.
 * Returns 0, or 1 when a pivot is exactly zero (numpy raises LinAlgError "Singular matrix"). */
__attribute__((visibility("hidden"))) int lu_factor(double* A, int* piv, int n) {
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
__attribute__((visibility("hidden"))) void lu_solve(const double* LU, const int* piv, int n, double* b) {
  for (int k = 0; k < n; k++)
    if (piv[k] != k) { double t = b[k]; b[k] = b[piv[k]]; b[piv[k]] = t; }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < i; j++) b[i] -= LU[n*i + j]*b[j];
  for (int i = n - 1; i >= 0; i--) {
    for (int j = i + 1; j < n; j++) b[i] -= LU[n*i + j]*b[j];
    b[i] /= LU[n*i + i];
  }
}
/* x = A^-1 b for a small n (<= 6 here or n joints); scratch: n*n doubles + n ints. 1 if singular. */
static int solve(const double* A, const double* b, double* x, int n, double* scratch, int* piv) {
  memcpy(scratch, A, sizeof(double)*(size_t)n*n);
  if (lu_factor(scratch, piv, n)) return 1;
  memcpy(x, b, sizeof(double)*(size_t)n);
  lu_solve(scratch, piv, n, x);
  return 0;
}
static int inverse(const double* A, double* Ainv, int n, double* scratch, int* piv) {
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

/* R = Rz(psi) Ry(theta) Rx(phi), body to world (eq 2.1-2.3; state.euler_to_rotation) */
__attribute__((visibility("hidden"))) void euler_to_rotation(double R[9], const double rpy[3]) {
  double cf = cos(rpy[0]), sf = sin(rpy[0]), ct = cos(rpy[1]), st = sin(rpy[1]);
  double cp = cos(rpy[2]), sp = sin(rpy[2]);
  R[0] = cp*ct; R[1] = -sp*cf + cp*st*sf; R[2] = sp*sf + cp*st*cf;
  R[3] = sp*ct; R[4] = cp*cf + sp*st*sf;  R[5] = -cp*sf + sp*st*cf;
  R[6] = -st;   R[7] = ct*sf;             R[8] = ct*cf;
}

/* ---- hydrodynamic bias (kinematics.hydrodynamic_bias, eq 4.8-4.21) ---------------------------- */
static void box_drag(double out[6], const double nur[6], const double* dp, double rho) {
  const double *size = dp, *area = dp + 3, *coef = dp + 6, *C = dp + 9;
  double speed = sqrt(dot3(nur, nur));
  for (int j = 0; j < 3; j++) out[j] += -0.5*rho*area[j]*coef[j]*nur[j]*speed;          /* eq 4.8 */
  for (int j = 0; j < 3; j++) {
    double mj = 0;
    for (int k = 0; k < 3; k++) {
      if (k == j) continue;
      int l = 3 - j - k;
      double Dl = size[l];
      mj -= 0.5*rho*C[3*j + k]*size[j]*(Dl*Dl*Dl*Dl)/32.0*nur[3 + j]*fabs(nur[3 + j]);   /* eq 4.9 */
    }
    out[3 + j] += mj;
  }
}

/* eq 4.11 by strip theory, as hydro.drag.cylinder_drag (the same formulas, in its order):
 * v_n(l) = alpha + l beta, |v_n|^2 = bb (l - l*)^2 + d2; S_p = int l^p |v_n| dl exactly
 * (cyl_closed) where the branch points l* +- i sqrt(d2/bb) lie within 3 half-lengths of the middle
 * along the axis and 10 off it, else by Gauss-Legendre on the whole length with the fewest of
 * 2, 4, 8, ng points whose rectangle (hydro.drag._RECTANGLE) excludes them (ng = 16: the nodes
 * passed from numpy's leggauss; 2, 4, 8: numpy's leggauss, printed to 17 digits). */
static void cyl_closed(double T[3], double t1, double t2, double bb, double d2) {
  double sb = sqrt(bb), sd = sqrt(d2);
  double q1 = bb*(t1*t1) + d2, q2 = bb*(t2*t2) + d2, s1 = sqrt(q1), s2 = sqrt(q2);
  double t0 = 0.5*(t2*s2 - t1*s1);
  if (d2 > 0.0) {
    double p1 = t1 >= 0.0 ? sb*t1 + s1 : d2/(s1 - sb*t1), p2 = t2 >= 0.0 ? sb*t2 + s2 : d2/(s2 - sb*t2);
    t0 += 0.5*d2/sb*log(p2/p1);
  }
  double e1 = s1 + sd, e2 = s2 + sd;
  double g1 = e1 > 0.0 ? t1*t1*(q1 + s1*sd + d2)/(3.0*e1) : 0.0;
  double g2 = e2 > 0.0 ? t2*t2*(q2 + s2*sd + d2)/(3.0*e2) : 0.0;
  T[0] = t0;
  T[1] = g2 - g1;
  T[2] = ((t2*(q2/bb)*s2 - t1*(q1/bb)*s1) - (d2/bb)*t0)/4.0;   /* q/bb: no overflow of q s */
}

static void cylinder_drag(double out[6], const double nur[6], const double* dp, double rho, int ng,
                          const double* gx, const double* gw) {
  static const double X2[2] = {-0.57735026918962573, 0.57735026918962573}, W2[2] = {1, 1};
  static const double X4[4] = {-0.86113631159405257, -0.33998104358485626, 0.33998104358485626,
                               0.86113631159405257};
  static const double W4[4] = {0.34785484513745357, 0.65214515486254643, 0.65214515486254643,
                               0.34785484513745357};
  static const double X8[8] = {-0.96028985649753618, -0.79666647741362673, -0.52553240991632899,
                               -0.18343464249564978, 0.18343464249564978, 0.52553240991632899,
                               0.79666647741362673, 0.96028985649753618};
  static const double W8[8] = {0.10122853629037706, 0.22238103445337443, 0.31370664587788688,
                               0.36268378337836166, 0.36268378337836166, 0.31370664587788688,
                               0.22238103445337443, 0.10122853629037706};
  /* half-sides of the rectangles around the Bernstein ellipses of 10^(9/(m-1)), m = 2, 4, 8, 16 */
  static const double RA[4] = {500000000, 500.00049999999999, 9.6793860178124085, 2.116130174342965};
  static const double RB[4] = {500000000, 499.99950000000001, 9.6275912710200977, 1.8649415311920072};
  const double *c = dp, *e = dp + 3;
  double h = dp[6], radius = dp[7], coef = dp[8];
  double a[3], b[3], alpha[3], beta[3];
  cross3(a, nur + 3, c);
  a[0] += nur[0]; a[1] += nur[1]; a[2] += nur[2];
  cross3(b, nur + 3, e);
  double ae = dot3(a, e), be = dot3(b, e);
  for (int j = 0; j < 3; j++) { alpha[j] = a[j] - ae*e[j]; beta[j] = b[j] - be*e[j]; }
  double bb = dot3(beta, beta);
  double lmin = bb > 0.0 ? -dot3(alpha, beta)/bb : 0.0;
  double perp[3] = {alpha[0] + lmin*beta[0], alpha[1] + lmin*beta[1], alpha[2] + lmin*beta[2]};
  double d2 = dot3(perp, perp), l2 = lmin*lmin, S[3];
  double cl = 3.0*h, cw = 10.0*h;
  if (bb > 0.0 && l2 <= cl*cl && d2 <= bb*(cw*cw)) {
    double T[3];
    cyl_closed(T, -h - lmin, h - lmin, bb, d2);
    S[0] = T[0];
    S[1] = T[1] + lmin*T[0];
    S[2] = T[2] + lmin*(2.0*T[1] + lmin*T[0]);
  } else {
    const double* xs[4] = {X2, X4, X8, gx};
    const double* ws[4] = {W2, W4, W8, gw};
    const int ms[4] = {2, 4, 8, ng};
    int k = ng == 16 ? 0 : 3;                   /* the cheaper levels exist for ng = 16 only */
    for (; k < 3; k++) {
      double ah = RA[k]*h, bh = RB[k]*h;
      if (!(l2 <= ah*ah && d2 <= bb*(bh*bh))) break;
    }
    const double *x = xs[k], *w = ws[k];
    double s0 = 0, s1 = 0, s2 = 0;
    for (int q = 0; q < ms[k]; q++) {
      double l = h*x[q], t = l - lmin;
      double dn = sqrt(bb*(t*t) + d2)*w[q], ldn = l*dn;
      s0 += dn; s1 += ldn; s2 += l*ldn;
    }
    S[0] = h*s0; S[1] = h*s1; S[2] = h*s2;
  }
  double kk = -0.5*rho*coef*2.0*radius;
  double force[3], first[3], m1[3], m2[3];
  for (int j = 0; j < 3; j++) {
    force[j] = kk*(alpha[j]*S[0] + beta[j]*S[1]);
    first[j] = kk*(alpha[j]*S[1] + beta[j]*S[2]);
  }
  cross3(m1, c, force);
  cross3(m2, e, first);
  for (int j = 0; j < 3; j++) { out[j] += force[j]; out[3 + j] += m1[j] + m2[j]; }
}

/* p = -beta^H of body i at velocity v with gravity, current velocity and acceleration (body frame) */
static void bias_force(const Model* m, int i, const double v[6], const double* G, double p[6]) {
  const double* r = REC(m, i);
  const double *g = G, *vf = G + 3, *af = G + 6;
  double Iv[6], beta[6];
  mat6_vec(Iv, r + M_I, v);               /* -v x* I v (eq 5.4 / 5.9, assumption A2) */
  const double a = v[0], b = v[1], c = v[2], w0 = v[3], w1 = v[4], w2 = v[5];
  beta[0] = w2*Iv[1] - w1*Iv[2];
  beta[1] = w0*Iv[2] - w2*Iv[0];
  beta[2] = w1*Iv[0] - w0*Iv[1];
  beta[3] = c*Iv[1] - b*Iv[2] + w2*Iv[4] - w1*Iv[5];
  beta[4] = a*Iv[2] - c*Iv[0] + w0*Iv[5] - w2*Iv[3];
  beta[5] = b*Iv[0] - a*Iv[1] + w1*Iv[3] - w0*Iv[4];
  const double* I = r + M_I;          /* gravity on the body's mass: I [g; 0] = [m g; m c x g] */
  for (int j = 0; j < 6; j++) beta[j] += I[6*j]*g[0] + I[6*j + 1]*g[1] + I[6*j + 2]*g[2];
  if (r[M_HYDRO] != 0.0) {
    const double* MA = r + M_MA;
    double nur[6] = {v[0] - vf[0], v[1] - vf[1], v[2] - vf[2], v[3], v[4], v[5]};     /* eq 4.4 / 5.1 */
    double rab[6] = {0, 0, 0, 0, 0, 0}, t[6];
    cross3(rab, v + 3, vf);                                      /* eq 4.18: current terms */
    rab[0] -= af[0]; rab[1] -= af[1]; rab[2] -= af[2];
    mat6_vec(t, MA, rab);
    for (int j = 0; j < 6; j++) beta[j] -= t[j];
    if (m->coriolis) {                                           /* eq 4.18: -C_A(nu_r) nu_r */
      double pm[6], x1[3], x2[3], x3[3];
      mat6_vec(pm, MA, nur);
      cross3(x1, nur + 3, pm);
      cross3(x2, nur, pm);
      cross3(x3, nur + 3, pm + 3);
      for (int j = 0; j < 3; j++) { beta[j] -= x1[j]; beta[3 + j] -= x2[j] + x3[j]; }
    }
    int drag = (int)r[M_DRAG];
    if (drag == 1) box_drag(beta, nur, r + M_DRAGP, m->rho);
    else if (drag == 2) cylinder_drag(beta, nur, r + M_DRAGP, m->rho, m->ng, m->gx, m->gw);
    double fb[3], cf[3];                                         /* eq 4.12-4.13 */
    for (int j = 0; j < 3; j++) fb[j] = r[M_DISP]*(af[j] - g[j]);
    cross3(cf, r + M_CB, fb);
    for (int j = 0; j < 3; j++) { beta[j] += fb[j]; beta[3 + j] += cf[j]; }
  }
  for (int j = 0; j < 6; j++) p[j] = -beta[j];
}

/* ---- outward pass (kinematics.kinematics, eq 5.1-5.10) ---------------------------------------- */
static void kinematics(Model* m, const double eta[6], const double nu[6], const double* q, const double* qd,
                       const double vf_w[3], const double af_w[3], int base_bias) {
  double R0[9];
  euler_to_rotation(R0, eta + 3);
  double* G0 = m->G;
  mat3T_vec(G0, R0, m->g);              /* eq 5.2 */
  mat3T_vec(G0 + 3, R0, vf_w);          /* eq 5.1 */
  mat3T_vec(G0 + 6, R0, af_w);          /* eq 5.3 */
  memcpy(m->v, nu, 6*sizeof(double));
  if (base_bias) bias_force(m, 0, m->v, G0, m->p);
  for (int i = 1; i < m->nb; i++) {
    const double* r = REC(m, i);
    int lam = (int)r[M_PARENT];
    double* E = m->E + 9*i;
    double* P = m->P + 3*i;
    double qi = q[i - 1], qdi = qd[i - 1];
    if (r[M_JTYPE] == 1.0) {             /* revolute: R = R_tree Rot(axis, q) about the anchor */
      double s = sin(qi), c1 = 1.0 - cos(qi);
      for (int k = 0; k < 9; k++) E[k] = r[M_R0T + k] - s*r[M_KR0T + k] + c1*r[M_KKR0T + k];
      if (r[M_HASANCHOR] != 0.0) {
        double ea[3];
        mat3T_vec(ea, E, r + M_ANCHOR);
        for (int k = 0; k < 3; k++) P[k] = r[M_PTREE + k] + r[M_R0A + k] - ea[k];
      } else {
        for (int k = 0; k < 3; k++) P[k] = r[M_PTREE + k];
      }
    } else {                             /* prismatic: p = p_tree + R_tree axis q */
      memcpy(E, r + M_R0T, 9*sizeof(double));
      for (int k = 0; k < 3; k++) P[k] = r[M_PTREE + k] + r[M_R0S + k]*qi;
    }
    double* Gi = m->G + 9*i;
    const double* Gl = m->G + 9*lam;
    for (int row = 0; row < 3; row++) mat3_vec(Gi + 3*row, E, Gl + 3*row);    /* eq 5.7 */
    double* vi = m->v + 6*i;
    x_motion(vi, E, P, m->v + 6*lam);                                          /* eq 5.6 */
    const double* S = r + M_S;
    double* ci = m->c + 6*i;              /* eq 5.8a/b: c = v x (S qd) */
    const double a0 = vi[0], a1 = vi[1], a2 = vi[2], w0 = vi[3], w1 = vi[4], w2 = vi[5];
    const double x = S[0], y = S[1], z = S[2], r0 = S[3], r1 = S[4], r2 = S[5];
    ci[0] = (w1*z - w2*y + a1*r2 - a2*r1)*qdi;
    ci[1] = (w2*x - w0*z + a2*r0 - a0*r2)*qdi;
    ci[2] = (w0*y - w1*x + a0*r1 - a1*r0)*qdi;
    ci[3] = (w1*r2 - w2*r1)*qdi;
    ci[4] = (w2*r0 - w0*r2)*qdi;
    ci[5] = (w0*r1 - w1*r0)*qdi;
    for (int k = 0; k < 6; k++) vi[k] += S[k]*qdi;
    bias_force(m, i, vi, Gi, m->p + 6*i);
  }
}

/* ---- ABA (aba.aba, eq 5.11-5.33) with no thrust and no external wrench -------------------------
 * Outputs nu_dot (6), qdd (n), coupling (6, at the CoM) and I0 (36, at the CoM) when non-NULL.
 * Returns 1 when an articulated inertia is singular. */
static int aba_run(Model* m, const double* tau, double nu_dot[6], double* qdd, double coupling[6], double I0[36],
                   double* scratch, int* piv) {
  int nb = m->nb;
  for (int i = 0; i < nb; i++) {
    memcpy(m->IA + 36*i, REC(m, i) + M_IH, 36*sizeof(double));
    memcpy(m->pA + 6*i, m->p + 6*i, 6*sizeof(double));
  }
  for (int i = nb - 1; i > 0; i--) {
    const double* r = REC(m, i);
    const double* S = r + M_S;
    double* IAi = m->IA + 36*i;
    double* pAi = m->pA + 6*i;
    double* Ui = m->U + 6*i;
    mat6_vec(Ui, IAi, S);                                  /* eq 5.11 */
    double Di = dot6(S, Ui);                               /* eq 5.12 */
    double ui = tau[i - 1] - dot6(S, pAi);                 /* eq 5.14 */
    if (Di == 0.0) return 1;
    m->D[i] = Di; m->u[i] = ui;
    double Ia[36], pa[6], Iac[6];
    for (int j = 0; j < 6; j++) {
      double uj = Ui[j]/Di;
      for (int k = 0; k < 6; k++) Ia[6*k + j] = IAi[6*k + j] - Ui[k]*uj;   /* eq 5.13 */
    }
    mat6_vec(Iac, Ia, m->c + 6*i);
    for (int j = 0; j < 6; j++) pa[j] = pAi[j] + Iac[j] + Ui[j]*(ui/Di);
    int lam = (int)r[M_PARENT];
    const double *E = m->E + 9*i, *P = m->P + 3*i;
    add_xtax(m->IA + 36*lam, E, P, Ia);                     /* eq 5.15 */
    double t[6];
    xt_force(t, E, P, pa);                                  /* eq 5.16 */
    for (int j = 0; j < 6; j++) m->pA[6*lam + j] += t[j];
  }
  double b0[6];
  for (int j = 0; j < 6; j++) b0[j] = -m->pA[j];
  if (solve(m->IA, b0, m->a, 6, scratch, piv)) return 1;  /* eq 5.28 */
  for (int i = 1; i < nb; i++) {
    const double* r = REC(m, i);
    const double* S = r + M_S;
    int lam = (int)r[M_PARENT];
    double* ai = m->a + 6*i;
    x_motion(ai, m->E + 9*i, m->P + 3*i, m->a + 6*lam);
    for (int j = 0; j < 6; j++) ai[j] += m->c[6*i + j];    /* eq 5.31 */
    double qi = (m->u[i] - dot6(m->U + 6*i, ai))/m->D[i];  /* eq 5.32 */
    if (qdd) qdd[i - 1] = qi;
    for (int j = 0; j < 6; j++) ai[j] += S[j]*qi;          /* eq 5.33 */
  }
  if (nu_dot) memcpy(nu_dot, m->a, 6*sizeof(double));
  if (coupling) {                                          /* eq 3.46-3.49 */
    double cw[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 1; i < nb; i++) {
      const double* r = REC(m, i);
      if ((int)r[M_PARENT] != 0) continue;
      double fi[6], t[6];
      mat6_vec(fi, m->IA + 36*i, m->a + 6*i);
      for (int j = 0; j < 6; j++) fi[j] += m->pA[6*i + j];
      xt_force(t, m->E + 9*i, m->P + 3*i, fi);
      for (int j = 0; j < 6; j++) cw[j] -= t[j];
    }
    double x[3];
    cross3(x, m->com0, cw);
    cw[3] -= x[0]; cw[4] -= x[1]; cw[5] -= x[2];
    memcpy(coupling, cw, sizeof cw);
  }
  if (I0) {   /* Tinv IA0: f_com = Tinv f_origin, Tinv = [[1, 0], [-c~, 1]] */
    memcpy(I0, m->IA, 36*sizeof(double));
    if (!m->com_at_origin) {
      const double* c = m->com0;
      for (int j = 0; j < 6; j++) {
        const double* col0 = m->IA + j;     /* column j, rows 0..2 at stride 6 */
        double f[3] = {col0[0], col0[6], col0[12]}, cf[3];
        cross3(cf, c, f);
        for (int k = 0; k < 3; k++) I0[6*(3 + k) + j] -= cf[k];
      }
    }
  }
  return 0;
}

/* ---- RNEA passes (rnea.transmitted_wrenches) on the kinematics in m ---------------------------
 * wrench: the vehicle wrench at the CoM (with_base), tau (n), coupling: arm on vehicle at the CoM. */
static void rnea_run(Model* m, const double nu_dot[6], const double* qdd, int with_base, double wrench[6],
                     double* tau, double coupling[6]) {
  int nb = m->nb;
  memcpy(m->a, nu_dot, 6*sizeof(double));
  for (int i = 1; i < nb; i++) {
    const double* r = REC(m, i);
    const double* S = r + M_S;
    int lam = (int)r[M_PARENT];
    double* ai = m->a + 6*i;
    x_motion(ai, m->E + 9*i, m->P + 3*i, m->a + 6*lam);
    for (int j = 0; j < 6; j++) ai[j] += m->c[6*i + j] + S[j]*qdd[i - 1];
    double* fi = m->f + 6*i;
    mat6_vec(fi, r + M_IH, ai);                            /* eq 4.19 */
    for (int j = 0; j < 6; j++) fi[j] += m->p[6*i + j];
  }
  double on[6] = {0, 0, 0, 0, 0, 0};
  for (int i = nb - 1; i > 0; i--) {
    const double* r = REC(m, i);
    double* fi = m->f + 6*i;
    tau[i - 1] = dot6(r + M_S, fi);
    int lam = (int)r[M_PARENT];
    double t[6];
    xt_force(t, m->E + 9*i, m->P + 3*i, fi);
    if (lam > 0) for (int j = 0; j < 6; j++) m->f[6*lam + j] += t[j];
    else for (int j = 0; j < 6; j++) on[j] -= t[j];
  }
  double x[3];
  if (with_base) {
    double w[6];
    mat6_vec(w, REC(m, 0) + M_IH, m->a);
    for (int j = 0; j < 6; j++) w[j] += m->p[j] - on[j];
    cross3(x, m->com0, w);
    w[3] -= x[0]; w[4] -= x[1]; w[5] -= x[2];
    memcpy(wrench, w, sizeof w);
  }
  if (coupling) {
    cross3(x, m->com0, on);
    memcpy(coupling, on, sizeof on);
    coupling[3] -= x[0]; coupling[4] -= x[1]; coupling[5] -= x[2];
  }
}

static size_t model_work_doubles(int nb) { return (size_t)nb*(9 + 3 + 6 + 6 + 9 + 6 + 36 + 6 + 6 + 1 + 1 + 6 + 6); }

/* Fill Model from the packed buffer; work: model_work_doubles(nb) doubles. 0 ok, else 1. */
static int model_init(Model* m, const double* buf, int len, double* work) {
  if (len < MH_GAUSS || (int)buf[MH_ABI] != CTL_ABI) return 1;
  m->nb = (int)buf[MH_NB];
  m->n = m->nb - 1;
  m->coriolis = buf[MH_CORIOLIS] != 0.0;
  m->rho = buf[MH_RHO];
  memcpy(m->g, buf + MH_G, 3*sizeof(double));
  memcpy(m->com0, buf + MH_COM0, 3*sizeof(double));
  m->com_at_origin = m->com0[0] == 0.0 && m->com0[1] == 0.0 && m->com0[2] == 0.0;
  m->ng = (int)buf[MH_NGAUSS];
  if (m->nb < 1 || m->ng < 1 || len != MH_GAUSS + 2*m->ng + m->nb*M_REC) return 1;
  m->gx = buf + MH_GAUSS;
  m->gw = buf + MH_GAUSS + m->ng;
  m->rec = buf + MH_GAUSS + 2*m->ng;
  int nb = m->nb;
  double* w = work;
  m->E = w; w += 9*nb;  m->P = w; w += 3*nb;  m->v = w; w += 6*nb;  m->c = w; w += 6*nb;
  m->G = w; w += 9*nb;  m->p = w; w += 6*nb;  m->IA = w; w += 36*nb; m->pA = w; w += 6*nb;
  m->U = w; w += 6*nb;  m->D = w; w += nb;    m->u = w; w += nb;     m->a = w; w += 6*nb;
  m->f = w;
  memset(work, 0, model_work_doubles(nb)*sizeof(double));
  for (int i = 1; i < nb; i++) if ((int)REC(m, i)[M_PARENT] < 0 || (int)REC(m, i)[M_PARENT] >= i) return 1;
  return 0;
}

/* ---- exported model functions (tests: compiled ABA / RNEA = Python) --------------------------- */
int urvm_ctl_abi(void) { return CTL_ABI; }
int urvm_ctl_model_record(void) { return M_REC; }

/* state: [eta 6, nu 6, q n, qd n, tau n, vf 3, af 3]; out: [nu_dot 6, qdd n, coupling 6, I0 36].
 * Returns 0, 1 bad buffer, 2 singular, -1 out of memory. */
int urvm_ctl_aba(const double* mbuf, int mlen, const double* st, double* out) {
  int nb = (int)mbuf[MH_NB];
  if (nb < 1 || nb > 100000) return 1;
  double* work = malloc((model_work_doubles(nb) + 36)*sizeof(double));
  if (!work) return -1;
  Model m;
  int rc = 1;
  int piv[6];
  if (!model_init(&m, mbuf, mlen, work)) {
    int n = m.n;
    kinematics(&m, st, st + 6, st + 12, st + 12 + n, st + 12 + 3*n, st + 15 + 3*n, 1);
    rc = aba_run(&m, st + 12 + 2*n, out, out + 6, out + 6 + n, out + 12 + n, work + model_work_doubles(nb), piv)
         ? 2 : 0;
  }
  free(work);
  return rc;
}

/* state: [eta 6, nu 6, q n, qd n, nu_dot 6, qdd n, vf 3, af 3]; with_base 0/1 (base_only_reaction);
 * out: [wrench 6, tau n, coupling 6]. */
int urvm_ctl_rnea(const double* mbuf, int mlen, const double* st, int with_base, double* out) {
  int nb = (int)mbuf[MH_NB];
  if (nb < 1 || nb > 100000) return 1;
  double* work = malloc(model_work_doubles(nb)*sizeof(double));
  if (!work) return -1;
  Model m;
  int rc = 1;
  if (!model_init(&m, mbuf, mlen, work)) {
    int n = m.n;
    const double* tail = st + 12 + 2*n;
    kinematics(&m, st, st + 6, st + 12, st + 12 + n, tail + 6 + n, tail + 9 + n, with_base);
    rnea_run(&m, tail, tail + 6, with_base, out, out + 6, out + 6 + n);
    if (!with_base) memset(out, 0, 6*sizeof(double));
    rc = 0;
  }
  free(work);
  return rc;
}

/* ---- Healey loads (thrusters.healey.propeller_loads, eq 4.31-4.40) -----------------------------
 * Per thruster: H_K1.. as HealeyParams.ORDER, then sin(pi - 2 pitch), cos(pi - 2 pitch). */
enum { H_K1, H_K2, H_KH, H_K3, H_K4, H_R, H_NGR, H_PITCH, H_AREA, H_CL, H_CD, H_S0, H_C0, H_N };

/* (g1, g2) = (thrust, tau_L). Evaluated on the half plane u_p >= 0 and negated back, as the Python
 * code, so odd symmetry holds bit for bit. With phi = atan2(u_a, u_p) and 2 alpha_e = (pi - 2 p) - 2 phi,
 * cos phi = u_p/|v|, sin phi = u_a/|v| and the double-angle identities give sin 2alpha_e, cos 2alpha_e
 * without trigonometric calls (13 evaluations per thruster and update in g1^-1): equal to the
 * Python formulas to rounding (tests compare to 1e-13 of the load scale). */
static inline void loads(const double* P, double rho, double om, double ua, double* thrust, double* tau_l) {
  double up = 0.7*P[H_R]*om/P[H_NGR];                      /* eq 4.32 */
  double sgn = (up < 0 || (up == 0 && ua < 0)) ? -1.0 : 1.0;
  up *= sgn; ua *= sgn;
  double v2 = up*up + ua*ua;                               /* eq 4.31 */
  if (!(v2 > 0)) {
    *thrust = sgn*0.0; *tau_l = 0.7*P[H_R]*(sgn*0.0);
    if (v2 != v2) { *thrust = v2; *tau_l = v2; }
    return;
  }
  double d2 = up*up - ua*ua, x2 = 2.0*up*ua;               /* v2 cos 2phi, v2 sin 2phi */
  double k = 0.5*rho*P[H_AREA];                            /* q = k v2 */
  double lift = k*P[H_CL]*(P[H_S0]*d2 - P[H_C0]*x2);       /* eq 4.35: q C_L sin 2alpha_e */
  double drag = k*P[H_CD]*(v2 - (P[H_C0]*d2 + P[H_S0]*x2)); /* eq 4.36: q C_D (1 - cos 2alpha_e) */
  double vn = sqrt(v2);
  *thrust = sgn*((up*lift - ua*drag)/vn);                  /* eq 4.39, theta = phi (eq 4.38) */
  *tau_l = 0.7*P[H_R]*(sgn*((ua*lift + up*drag)/vn));      /* eq 4.40 */
}

void urvm_ctl_loads(const double* P, double rho, int count, const double* om, const double* ua, double* thrust,
                    double* tau_l) {
  for (int i = 0; i < count; i++) loads(P, rho, om[i], ua[i], thrust + i, tau_l + i);
}

/* g1^-1 (eq 6.43) as control.thruster_control.thrust_inverse, for all h thrusters: per thruster the
 * bracket [0, +-omega_max] on the side g1(0) - thrust points to, then Illinois iterations until
 * |g1 - thrust| <= tol (1 + |thrust|). The thrusters iterate side by side, a converged one frozen (as
 * the vectorised Python code does), so each follows exactly its own sequence and the independent
 * evaluations overlap in the CPU. status[j]: 0 ok, 1 not finite, 2 unreachable, 3 no convergence. */
static void thrust_inverse(const double* thr, int stride, int h, double rho, const double* T, const double* ua,
                           double omega_max, double tol, int max_iter, double* out, int* status) {
  double a[16], b[16], fa[16], fb[16], tolf[16];
  int active[16];
  for (int j = 0; j < h; j++) {
    const double* P = thr + stride*j;
    double g, dummy;
    active[j] = 0;
    status[j] = 0;
    out[j] = 0.0;
    if (!isfinite(T[j]) || !isfinite(ua[j])) { status[j] = 1; continue; }
    loads(P, rho, 0.0, ua[j], &g, &dummy);
    fa[j] = g - T[j];
    a[j] = 0.0;
    b[j] = (fa[j] < 0.0 ? 1.0 : -1.0)*omega_max;
    loads(P, rho, b[j], ua[j], &g, &dummy);
    fb[j] = g - T[j];
    int sa = (fa[j] > 0) - (fa[j] < 0), sb = (fb[j] > 0) - (fb[j] < 0);
    if (sa == sb && fa[j] != 0.0) { status[j] = 2; continue; }
    tolf[j] = tol*(1.0 + fabs(T[j]));
    if (fabs(fa[j]) <= tolf[j]) { b[j] = a[j]; fb[j] = fa[j]; }
    active[j] = 1;
  }
  for (int it = 0; it < max_iter; it++) {
    int any = 0;
    for (int j = 0; j < h; j++) {
      if (!active[j]) continue;
      if (fabs(fb[j]) <= tolf[j]) { active[j] = 0; out[j] = b[j]; continue; }
      any = 1;
      double den = fb[j] - fa[j];
      double cc = den != 0.0 ? b[j] - fb[j]*(b[j] - a[j])/den : 0.5*(a[j] + b[j]);
      double g, dummy;
      loads(thr + stride*j, rho, cc, ua[j], &g, &dummy);
      double fc = g - T[j];
      int sc = (fc > 0) - (fc < 0), sb = (fb[j] > 0) - (fb[j] < 0);
      if (sc != sb) { a[j] = b[j]; fa[j] = fb[j]; }
      else fa[j] = 0.5*fa[j];                              /* Illinois: halve the stale end */
      b[j] = cc; fb[j] = fc;
    }
    if (!any) break;
  }
  for (int j = 0; j < h; j++) if (active[j]) status[j] = 3;
}

/* ---- controller ------------------------------------------------------------------------------ */
/* controller header (doubles), then the tables at the offsets it gives */
enum {
  C_ABI = 0, C_KIND = 1 /* 0 aba, 1 newton-euler */, C_INERTIA = 2 /* 0 gains, 1 model */,
  C_PERIOD = 3, C_ND = 4, C_H = 5, C_ALLOC = 6 /* 0 even, 1 pinv */, C_HAS_LIMITS = 7,
  C_HAS_VLIM = 8, C_VLIM = 9, C_RHO = 10, C_OMEGA_MAX = 11, C_TOL = 12, C_MAX_ITER = 13,
  C_HAS_TARGET = 14, C_TARGET = 15,       /* 6 */
  C_OFF_GAINS = 21,   /* nd x [idx, lam, eta, phi, F, F_rel, beta, inertia_hat] */
  C_OFF_THR = 22,     /* h x [position 3, direction 3, gain, H_N healey] */
  C_OFF_ORDER = 23,   /* h: thruster indices in the order thrust_inverse meets them (groups) */
  C_OFF_LAM = 24,     /* Lambda 6 x h */
  C_OFF_LIMITS = 25,  /* lo h, hi h */
  C_OFF_EVEN = 26,    /* 2 x [row, i0, i1, Ainv 4] */
  C_OFF_PINV = 27,    /* h x 6 pinv(Lambda); with limits (2^h) x (h x 6), pinv(Lambda[:, free]) per free mask */
  C_LEN = 28,
  G_REC = 8, T_REC = 7 + H_N
};

/* diagnostics layout: s nd, k nd, f_hat 6, error_body 6, wrench 6, thrust h, ua h, omega_d h, volts h,
 * I0 36 (aba) / M_v^-1 (newton-euler), qdd n, W 6 (newton-euler: wrench at zero vehicle acceleration) */
typedef struct {
  Model m;
  const double* cfg;
  int kind, inertia, nd, h, n, alloc, has_limits, has_vlim, max_iter;
  double period, vlim, rho, omega_max, tol;
  const double *gains, *thr, *lam, *lo, *hi, *even, *pinv;
  int order[64];
  /* ZOH state (StationKeeper) */
  int has_t0, has_volts, has_target;
  double t0, target_own[6];
  double* target;                    /* target_own, or the caller's 6 doubles (urvm_ctl_bind_target) */
  double k;                          /* the next update index (a whole number; double as in Python's float math) */
  /* thruster controller state (ThrustController) */
  int has_t;
  double t_obs;
  double *ua, *tau_d, *u0, *volts;
  /* Newton-Euler */
  int have_mv;
  double Mv_inv[36];
  /* scratch */
  double* diag;
  int ndiag;
  double* scr;       /* max(n, 6)^2 + more */
  int* piv;
  double* mbuf;      /* owned copy of the model buffer */
  double* cbuf;      /* owned copy of the controller buffer */
  int err_index;
} Ctl;

typedef struct { int s, k, f_hat, err, wrench, thrust, ua, omega_d, volts, inv, qdd, W, len; } DiagLayout;

static DiagLayout diag_layout(int nd, int h, int n) {
  DiagLayout L;
  int o = 0;
  L.s = o; o += nd; L.k = o; o += nd; L.f_hat = o; o += 6; L.err = o; o += 6; L.wrench = o; o += 6;
  L.thrust = o; o += h; L.ua = o; o += h; L.omega_d = o; o += h; L.volts = o; o += h; L.inv = o; o += 36;
  L.qdd = o; o += n; L.W = o; o += 6; L.len = o;
  return L;
}

int urvm_ctl_diag_size(const void* handle) {
  const Ctl* c = handle;
  return c->ndiag;
}
int urvm_ctl_error_index(const void* handle) { return ((const Ctl*)handle)->err_index; }

void urvm_ctl_free(void* handle) {
  Ctl* c = handle;
  if (!c) return;
  free(c->mbuf);
  free(c->cbuf);
  free(c);
}

void urvm_ctl_reset(void* handle) {
  Ctl* c = handle;
  c->has_t0 = 0; c->has_volts = 0; c->k = 0;
  c->has_target = c->cfg[C_HAS_TARGET] != 0.0;
  memcpy(c->target, c->cfg + C_TARGET, 6*sizeof(double));
  c->has_t = 0; c->t_obs = 0;
  for (int j = 0; j < c->h; j++) { c->ua[j] = 0; c->tau_d[j] = 0; c->u0[j] = 0; c->volts[j] = 0; }
  memset(c->diag, 0, (size_t)c->ndiag*sizeof(double));
}

/* A controller from the packed model and controller buffers (copied). NULL on a bad buffer. */
void* urvm_ctl_new(const double* mbuf, int mlen, const double* cbuf, int clen) {
  if (mlen < MH_GAUSS || clen < C_LEN || (int)cbuf[C_ABI] != CTL_ABI) return NULL;
  int nb = (int)mbuf[MH_NB];
  int nd = (int)cbuf[C_ND], h = (int)cbuf[C_H], n = nb - 1;
  if (nb < 1 || nb > 100000 || nd < 0 || nd > 6 || h < 1 || h > 16) return NULL;
  DiagLayout L = diag_layout(nd, h, n);
  int nmax = n > 6 ? n : 6;
  size_t nscr = (size_t)nmax*nmax + (size_t)(n + 1)*(6 + n) + 8*(size_t)nmax + 64;
  size_t ndbl = model_work_doubles(nb) + 4*(size_t)h + (size_t)L.len + nscr;
  Ctl* c = calloc(1, sizeof(Ctl) + ndbl*sizeof(double) + (size_t)nmax*sizeof(int) + 16);
  if (!c) return NULL;
  c->mbuf = malloc((size_t)mlen*sizeof(double));
  c->cbuf = malloc((size_t)clen*sizeof(double));
  if (!c->mbuf || !c->cbuf) { urvm_ctl_free(c); return NULL; }
  memcpy(c->mbuf, mbuf, (size_t)mlen*sizeof(double));
  memcpy(c->cbuf, cbuf, (size_t)clen*sizeof(double));
  double* w = (double*)(c + 1);
  if (model_init(&c->m, c->mbuf, mlen, w)) { urvm_ctl_free(c); return NULL; }
  w += model_work_doubles(nb);
  c->ua = w; w += h; c->tau_d = w; w += h; c->u0 = w; w += h; c->volts = w; w += h;
  c->diag = w; w += L.len; c->ndiag = L.len;
  c->scr = w; w += nscr;
  c->piv = (int*)w;
  const double* cfg = c->cbuf;
  c->cfg = cfg;
  c->target = c->target_own;
  c->kind = (int)cfg[C_KIND]; c->inertia = (int)cfg[C_INERTIA]; c->period = cfg[C_PERIOD];
  c->nd = nd; c->h = h; c->n = n; c->alloc = (int)cfg[C_ALLOC]; c->has_limits = cfg[C_HAS_LIMITS] != 0.0;
  c->has_vlim = cfg[C_HAS_VLIM] != 0.0; c->vlim = cfg[C_VLIM]; c->rho = cfg[C_RHO];
  c->omega_max = cfg[C_OMEGA_MAX]; c->tol = cfg[C_TOL]; c->max_iter = (int)cfg[C_MAX_ITER];
  /* the tables, in order, with their sizes: the buffer must be exactly these */
  int offs[] = {C_OFF_GAINS, C_OFF_THR, C_OFF_ORDER, C_OFF_LAM, C_OFF_LIMITS, C_OFF_EVEN, C_OFF_PINV};
  long sizes[] = {(long)nd*G_REC, (long)h*T_REC, h, 6L*h, 2L*h, 14, c->alloc != 1 ? 0 : c->has_limits ? (1L << h)*h*6 : 6L*h};
  long at = C_LEN;
  for (int k = 0; k < 7; k++) {
    if (cfg[offs[k]] != (double)at) { urvm_ctl_free(c); return NULL; }
    at += sizes[k];
  }
  if (at != clen) { urvm_ctl_free(c); return NULL; }
  c->gains = cfg + (int)cfg[C_OFF_GAINS];
  c->thr = cfg + (int)cfg[C_OFF_THR];
  c->lam = cfg + (int)cfg[C_OFF_LAM];
  c->lo = cfg + (int)cfg[C_OFF_LIMITS];
  c->hi = c->lo + h;
  c->even = cfg + (int)cfg[C_OFF_EVEN];
  c->pinv = cfg + (int)cfg[C_OFF_PINV];
  for (int j = 0; j < h; j++) {
    int o = (int)cfg[(int)cfg[C_OFF_ORDER] + j];
    if (o < 0 || o >= h) { urvm_ctl_free(c); return NULL; }
    c->order[j] = o;
  }
  for (int i = 0; i < nd; i++) {
    int j = (int)c->gains[G_REC*i];
    if (j < 0 || j > 5) { urvm_ctl_free(c); return NULL; }
  }
  urvm_ctl_reset(c);
  return c;
}

/* np.mod(x, 2 pi) semantics (npy_divmod: the result takes the divisor's sign) */
static inline double wrap_angle(double d) {
  const double two_pi = 2.0*PI;
  double x = d + PI;
  double r = fmod(x, two_pi);
  if (r != 0.0) { if (r < 0) r += two_pi; }
  else r = copysign(0.0, two_pi);
  return r - PI;
}

static inline double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* allocation.EvenSplit / PseudoInverse (eq 4.46) */
static void allocate(const Ctl* c, const double f[6], double* tau) {
  int h = c->h;
  if (c->alloc == 0) {
    for (int j = 0; j < h; j++) tau[j] = 0.0;
    for (int pr = 0; pr < 2; pr++) {
      const double* e = c->even + 7*pr;
      int row = (int)e[0], i0 = (int)e[1], i1 = (int)e[2];
      double x = f[row], y = 0.5*f[5];
      tau[i0] = e[3]*x + e[4]*y;
      tau[i1] = e[5]*x + e[6]*y;
    }
    if (c->has_limits) for (int j = 0; j < h; j++) tau[j] = clip(tau[j], c->lo[j], c->hi[j]);
    return;
  }
  unsigned full = (1u << h) - 1u;
  const double* P = c->has_limits ? c->pinv + (size_t)full*h*6 : c->pinv;
  for (int j = 0; j < h; j++) tau[j] = dot6(P + 6*j, f);
  if (!c->has_limits) return;
  const double *lo = c->lo, *hi = c->hi;
  unsigned free_ = full;
  double fixed[16] = {0};
  for (int round = 0; round < h; round++) {
    unsigned over = 0;
    for (int j = 0; j < h; j++)
      if ((free_ >> j & 1u) && (tau[j] < lo[j] || tau[j] > hi[j])) over |= 1u << j;
    if (!over) break;
    for (int j = 0; j < h; j++) if (over >> j & 1u) fixed[j] = clip(tau[j], lo[j], hi[j]);
    free_ &= ~over;
    for (int j = 0; j < h; j++) tau[j] = fixed[j];
    if (free_) {
      double rem[6];
      for (int r = 0; r < 6; r++) {
        double s = 0;
        for (int j = 0; j < h; j++) if (!(free_ >> j & 1u)) s += c->lam[h*r + j]*fixed[j];
        rem[r] = f[r] - s;
      }
      const double* Pm = c->pinv + (size_t)free_*h*6;
      int row = 0;
      for (int j = 0; j < h; j++) if (free_ >> j & 1u) tau[j] = dot6(Pm + 6*(row++), rem);
    }
  }
  for (int j = 0; j < h; j++) tau[j] = clip(tau[j], lo[j], hi[j]);
}

/* ThrustController._ua_dot (eq 6.40) with the held demand */
static inline double ua_dot(const Ctl* c, int j, double ua) {
  const double* P = c->thr + T_REC*j + 7;
  double ub = ua - c->u0[j];
  return (-P[H_K4]*ub*fabs(ub) + c->tau_d[j])/P[H_K3];
}

/* ThrustController._observe: RK4 steps <= 1 ms over the time since the last call. 1 if time went back,
 * 2 if the span needs more than MAX_OBSERVER_STEPS steps (the Python loop would run for days). */
#define MAX_OBSERVER_STEPS 1e7
static int observe(Ctl* c, double t) {
  if (!c->has_t) { c->has_t = 1; c->t_obs = t; return 0; }
  double span = t - c->t_obs;
  if (span < 0) return 1;
  double steps = span > 0 ? ceil(span/0.001 - 1e-9) : 0.0;
  if (!(steps <= MAX_OBSERVER_STEPS)) return 2;
  long long n = (long long)steps;
  for (int j = 0; j < c->h; j++) {
    double u = c->ua[j];
    for (long long s = 0; s < n; s++) {
      double hh = span/(double)n;
      double k1 = ua_dot(c, j, u);
      double k2 = ua_dot(c, j, u + 0.5*hh*k1);
      double k3 = ua_dot(c, j, u + 0.5*hh*k2);
      double k4 = ua_dot(c, j, u + hh*k3);
      u = u + hh/6.0*(k1 + 2*k2 + 2*k3 + k4);
    }
    c->ua[j] = u;
  }
  c->t_obs = t;
  return 0;
}

/* Newton-Euler comparator (control.newton_euler): f_hat = -M_v^-1 W(0, qdd), qdd from the arm's
 * RNEA forward dynamics on an unaccelerated base. Kinematics are computed once: the n + 1 RNEA
 * calls of the Python code share the state. */
static int ne_vehicle_inertia(Ctl* c) {
  Model* m = &c->m;
  int n = m->n;
  double z6[6] = {0}, zero3[3] = {0};
  double* zq = c->scr;          /* n zeros, then tau scratch */
  double* tq = zq + n;
  for (int i = 0; i < n; i++) zq[i] = 0.0;
  /* the reference configuration, at rest, in still water: zq doubles as q = qd = 0 */
  kinematics(m, z6, z6, zq, zq, zero3, zero3, 1);
  double M[36], base[6], w[6], cw[6];
  rnea_run(m, z6, zq, 1, w, tq, cw);
  for (int j = 0; j < 6; j++) base[j] = w[j] + cw[j];
  for (int k = 0; k < 6; k++) {
    double e[6] = {0};
    e[k] = 1.0;
    rnea_run(m, e, zq, 1, w, tq, cw);
    for (int j = 0; j < 6; j++) M[6*j + k] = (w[j] + cw[j]) - base[j];
  }
  double Ms[36];
  for (int i = 0; i < 6; i++) for (int j = 0; j < 6; j++) Ms[6*i + j] = 0.5*(M[6*i + j] + M[6*j + i]);
  if (inverse(Ms, c->Mv_inv, 6, tq + n, c->piv)) return 1;
  c->have_mv = 1;
  return 0;
}

static int ne_acceleration(Ctl* c, const double* eta, const double* nu, const double* q, const double* qd,
                           const double* tau, const double* vf, const double* af, double f_hat[6], double* qdd,
                           double W[6]) {
  Model* m = &c->m;
  int n = m->n;
  if (!c->have_mv && ne_vehicle_inertia(c)) return 1;
  kinematics(m, eta, nu, q, qd, vf, af, 1);
  double* zq = c->scr;
  double* tau0 = zq + n;
  double* dT = tau0 + n;           /* n x n, column j at dT[j*n ..] */
  double* dW = dT + (size_t)n*n;   /* n x 6 */
  double* lu = dW + (size_t)6*n;   /* n x n */
  double* rhs = lu + (size_t)n*n;
  double z6[6] = {0}, W0[6], cw[6], Wj[6];
  for (int i = 0; i < n; i++) zq[i] = 0.0;
  rnea_run(m, z6, zq, 1, W0, tau0, cw);
  for (int j = 0; j < n; j++) {
    zq[j] = 1.0;
    double* col = dT + (size_t)j*n;
    rnea_run(m, z6, zq, 1, Wj, col, cw);
    zq[j] = 0.0;
    for (int i = 0; i < n; i++) col[i] -= tau0[i];
    for (int r = 0; r < 6; r++) dW[6*j + r] = Wj[r] - W0[r];
  }
  for (int i = 0; i < n; i++) {
    for (int j = 0; j < n; j++) lu[n*i + j] = dT[(size_t)j*n + i];
    rhs[i] = tau[i] - tau0[i];
  }
  if (n > 0) {
    if (lu_factor(lu, c->piv, n)) return 1;
    lu_solve(lu, c->piv, n, rhs);
  }
  for (int i = 0; i < n; i++) qdd[i] = rhs[i];
  for (int r = 0; r < 6; r++) {
    double s = 0;
    for (int j = 0; j < n; j++) s += dW[6*j + r]*qdd[j];
    W[r] = W0[r] + s;
  }
  for (int r = 0; r < 6; r++) f_hat[r] = -dot6(c->Mv_inv + 6*r, W);
  return 0;
}

/* ThrusterDriver / ThrustController.__call__ (eq 6.40-6.45): the thrust demand in the diagnostics'
 * thrust slot -> voltages there, the u_a observer advanced to t. with_u0: the shroud speeds u0 from
 * nu (and the current if known); 0: u0 = 0 (ThrustController called without u0). */
static int drive(Ctl* c, double t, const double* nu, const double R[9], int has_cur, const double* vf,
                 const double* omega, int with_u0) {
  int nd = c->nd, h = c->h, n = c->n;
  DiagLayout L = diag_layout(nd, h, n);
  double* dg = c->diag;
  /* shroud speeds u0 (eq 4.44, assumption A13): d . (v - R^T v_f + w x r) */
  double rel[3] = {nu[0], nu[1], nu[2]};
  if (has_cur) {
    double rv[3];
    mat3T_vec(rv, R, vf);
    for (int j = 0; j < 3; j++) rel[j] = nu[j] - rv[j];
  }
  double* thrust = dg + L.thrust;
  int ob = observe(c, t);
  if (ob) return ob == 1 ? 6 : 8;
  for (int j = 0; j < h; j++) {
    const double* T = c->thr + T_REC*j;
    double wr[3];
    cross3(wr, nu + 3, T);
    double x[3] = {rel[0] + wr[0], rel[1] + wr[1], rel[2] + wr[2]};
    c->u0[j] = with_u0 ? dot3(T + 3, x) : 0.0;
    c->tau_d[j] = thrust[j];
  }
  double* ua = dg + L.ua;
  double* wd = dg + L.omega_d;
  memcpy(ua, c->ua, (size_t)h*sizeof(double));
  int status[16];
  thrust_inverse(c->thr + 7, T_REC, h, c->rho, thrust, ua, c->omega_max, c->tol, c->max_iter, wd, status);
  for (int o = 0; o < h; o++) {     /* the first failure in the order the Python groups meet them */
    int j = c->order[o];
    if (status[j]) { c->err_index = j; return status[j] + 1; }
  }
  double* v = dg + L.volts;
  for (int j = 0; j < h; j++) {
    const double* T = c->thr + T_REC*j;
    const double* P = T + 7;
    double g1, g2;
    loads(P, c->rho, omega[j], ua[j], &g1, &g2);
    /* eq 6.44-6.45 with r/k_m = kh/k2 and k_b = k1/k2 (b_m = 0, eq 4.29) */
    double vj = (P[H_KH]/P[H_K2])*(g2 + T[6]*(omega[j] - wd[j])) + (P[H_K1]/P[H_K2])*wd[j];
    if (c->has_vlim) vj = clip(vj, -c->vlim, c->vlim);
    v[j] = vj;
  }
  return 0;
}

/* One control update (StationKeeper._update). Returns 0, or an error code (err_index names the
 * thruster): 2 thrust not finite, 3 unreachable, 4 no convergence, 5 singular model inertia,
 * 6 time went backwards, 8 an observer span beyond MAX_OBSERVER_STEPS ms. The thruster state advances before a g1^-1 failure, as in Python. */
static int update(Ctl* c, double t, const double* eta, const double* nu, const double* q, const double* qd,
                  const double* tau, const double* omega, int has_cur, const double* vf, const double* af) {
  int nd = c->nd, h = c->h, n = c->n;
  DiagLayout L = diag_layout(nd, h, n);
  double* dg = c->diag;
  double R[9], dp[3], e[6];
  euler_to_rotation(R, eta + 3);
  for (int j = 0; j < 3; j++) dp[j] = eta[j] - c->target[j];
  mat3T_vec(e, R, dp);
  for (int j = 0; j < 3; j++) e[3 + j] = wrap_angle(eta[3 + j] - c->target[3 + j]);
  double zero3[3] = {0, 0, 0};
  const double* cvf = has_cur ? vf : zero3;
  const double* caf = has_cur ? af : zero3;
  double f_hat[6];
  double* inv = dg + L.inv;
  if (c->kind == 0) {
    double I0[36];
    kinematics(&c->m, eta, nu, q, qd, cvf, caf, 1);
    if (aba_run(&c->m, tau, f_hat, NULL, NULL, c->inertia ? I0 : NULL, c->scr, c->piv)) return 5;
    if (c->inertia && inverse(I0, inv, 6, c->scr, c->piv)) return 5;
  } else {
    if (ne_acceleration(c, eta, nu, q, qd, tau, cvf, caf, f_hat, dg + L.qdd, dg + L.W)) return 5;
    memcpy(inv, c->Mv_inv, sizeof c->Mv_inv);
  }
  double a_c[6], wrench[6] = {0, 0, 0, 0, 0, 0};
  for (int i = 0; i < nd; i++) {
    const double* g = c->gains + G_REC*i;
    int j = (int)g[0];
    double lam = g[1], eta_g = g[2], phi = g[3], F0 = g[4], Frel = g[5], beta = g[6];
    double s = nu[j] + lam*e[j];                                               /* eq 6.12 */
    double F = F0 + Frel*fabs(f_hat[j]);
    double k = beta*(F + eta_g) + (beta - 1.0)*(fabs(f_hat[j]) + fabs(-0.0 + lam*nu[j]));   /* eq 6.35 */
    a_c[i] = -f_hat[j] + 0.0 - lam*nu[j] - k*clip(s/phi, -1.0, 1.0);            /* eq 6.39 */
    dg[L.s + i] = s;
    dg[L.k + i] = k;
  }
  if (c->inertia) {
    double B[36], x[6];
    for (int i = 0; i < nd; i++)
      for (int l = 0; l < nd; l++) B[nd*i + l] = inv[6*(int)c->gains[G_REC*i] + (int)c->gains[G_REC*l]];
    if (nd && solve(B, a_c, x, nd, c->scr, c->piv)) return 5;
    for (int i = 0; i < nd; i++) wrench[(int)c->gains[G_REC*i]] = x[i];
  } else {
    for (int i = 0; i < nd; i++) wrench[(int)c->gains[G_REC*i]] = c->gains[G_REC*i + 7]*a_c[i];   /* eq 6.39 */
  }
  memcpy(dg + L.f_hat, f_hat, sizeof f_hat);
  memcpy(dg + L.err, e, sizeof e);
  memcpy(dg + L.wrench, wrench, sizeof wrench);
  allocate(c, wrench, dg + L.thrust);
  return drive(c, t, nu, R, has_cur, vf, omega, 1);
}


/* StationKeeper.__call__: the measurement in = [t, eta 6, nu 6, q n, qd n, tau n, omega h, has_current,
 * v_f 3, a_f 3]; writes the held voltages to volts (h). *updated = 1 when this call recomputed them
 * (the diagnostics are then fresh). Returns update()'s code. */
int urvm_ctl_call(void* handle, const double* in, double* volts, int* updated) {
  Ctl* c = handle;
  int n = c->n, h = c->h;
  double t = in[0];
  const double *eta = in + 1, *nu = in + 7, *q = in + 13, *qd = q + n, *tau = qd + n, *omega = tau + n;
  const double* cur = omega + h;
  *updated = 0;
  if (!c->has_t0) {
    c->has_t0 = 1;
    c->t0 = t;
    if (!c->has_target) { memcpy(c->target, eta, 6*sizeof(double)); c->has_target = 1; }
  }
  if (!c->has_volts || t >= c->t0 + c->k*c->period - 1e-9*c->period) {
    int rc = update(c, t, eta, nu, q, qd, tau, omega, cur[0] != 0.0, cur + 1, cur + 4);
    if (rc) return rc;
    memcpy(c->volts, c->diag + diag_layout(c->nd, h, n).volts, (size_t)h*sizeof(double));
    c->has_volts = 1;
    c->k = floor((t - c->t0)/c->period + 1e-9) + 1.0;
    *updated = 1;
  }
  memcpy(volts, c->volts, (size_t)h*sizeof(double));
  return 0;
}

/* The low-level loop alone (ThrusterDriver, ThrustController): cmd is a body wrench (6, allocated
 * first; is_wrench = 1) or the thrust demand (h); eta gives R for u0. with_u0 as in drive(). Writes
 * the voltages to volts (h); the diagnostics' thrust, ua, omega_d and volts slots are fresh. */
int urvm_ctl_drive(void* handle, double t, const double* eta, const double* nu, const double* omega,
                   const double* cmd, int is_wrench, int with_u0, double* volts) {
  Ctl* c = handle;
  DiagLayout L = diag_layout(c->nd, c->h, c->n);
  double R[9];
  euler_to_rotation(R, eta + 3);
  if (is_wrench) allocate(c, cmd, c->diag + L.thrust);
  else memcpy(c->diag + L.thrust, cmd, (size_t)c->h*sizeof(double));
  int rc = drive(c, t, nu, R, 0, NULL, omega, with_u0);
  if (rc) return rc;
  memcpy(volts, c->diag + L.volts, (size_t)c->h*sizeof(double));
  return 0;
}

/* Whether urvm_ctl_call at time t recomputes (the sensors of a closed loop sample only then). */
int urvm_ctl_due(const void* handle, double t) {
  const Ctl* c = handle;
  return !c->has_volts || !c->has_t0 || t >= c->t0 + c->k*c->period - 1e-9*c->period;
}

int urvm_ctl_sizes(const void* handle, int* out) {   /* n, h, nd, ndiag, input size */
  const Ctl* c = handle;
  out[0] = c->n; out[1] = c->h; out[2] = c->nd; out[3] = c->ndiag; out[4] = 1 + 12 + 3*c->n + c->h + 7;
  return 0;
}

const double* urvm_ctl_diag(const void* handle) { return ((const Ctl*)handle)->diag; }

/* The desired pose (6 doubles) is read from target at every update and written there at the first
 * call when unset: Python binds keeper.target's own array (which must outlive the controller, or be
 * unbound with NULL), so setting or editing the target works as on the Python path. The current
 * target is copied over. has: whether a target is set (0: the pose at the next first call). */
void urvm_ctl_bind_target(void* handle, double* target) {
  Ctl* c = handle;
  double* to = target ? target : c->target_own;
  if (to != c->target) memcpy(to, c->target, 6*sizeof(double));
  c->target = to;
}
void urvm_ctl_set_has_target(void* handle, int has) { ((Ctl*)handle)->has_target = has != 0; }

/* The mutable state (for copies and pickles): [has_t0, t0, has_target, target 6, k, has_t, t_obs,
 * ua h, tau_d h, u0 h, has_volts, volts h, diagnostics]. M_v^-1 is not part of it: it is recomputed. */
int urvm_ctl_state_size(const void* handle) {
  const Ctl* c = handle;
  return 12 + 4*c->h + 1 + c->ndiag;
}

void urvm_ctl_get_state(const void* handle, double* out) {
  const Ctl* c = handle;
  int h = c->h;
  out[0] = c->has_t0; out[1] = c->t0; out[2] = c->has_target;
  memcpy(out + 3, c->target, 6*sizeof(double));
  out[9] = c->k; out[10] = c->has_t; out[11] = c->t_obs;
  memcpy(out + 12, c->ua, (size_t)h*sizeof(double));
  memcpy(out + 12 + h, c->tau_d, (size_t)h*sizeof(double));
  memcpy(out + 12 + 2*h, c->u0, (size_t)h*sizeof(double));
  out[12 + 3*h] = c->has_volts;
  memcpy(out + 13 + 3*h, c->volts, (size_t)h*sizeof(double));
  memcpy(out + 13 + 4*h, c->diag, (size_t)c->ndiag*sizeof(double));
}

void urvm_ctl_set_state(void* handle, const double* in) {
  Ctl* c = handle;
  int h = c->h;
  c->has_t0 = in[0] != 0.0; c->t0 = in[1]; c->has_target = in[2] != 0.0;
  memcpy(c->target, in + 3, 6*sizeof(double));
  c->k = in[9]; c->has_t = in[10] != 0.0; c->t_obs = in[11];
  memcpy(c->ua, in + 12, (size_t)h*sizeof(double));
  memcpy(c->tau_d, in + 12 + h, (size_t)h*sizeof(double));
  memcpy(c->u0, in + 12 + 2*h, (size_t)h*sizeof(double));
  c->has_volts = in[12 + 3*h] != 0.0;
  memcpy(c->volts, in + 13 + 3*h, (size_t)h*sizeof(double));
  memcpy(c->diag, in + 13 + 4*h, (size_t)c->ndiag*sizeof(double));
}

/* Latency of urvm_ctl_call over a recorded sequence of measurements (count x stride doubles), each
 * forcing an update (the period is reset before each call so the ZOH never holds): ns[i] per call.
 * Returns the first error code, or 0. */
int urvm_ctl_bench(void* handle, const double* ins, int count, int stride, double* ns) {
  Ctl* c = handle;
  double volts[16];
  int updated;
  for (int i = 0; i < count; i++) {
    struct timespec a, b;
    c->has_volts = 0;
    clock_gettime(CLOCK_MONOTONIC, &a);
    int rc = urvm_ctl_call(c, ins + (size_t)i*stride, volts, &updated);
    clock_gettime(CLOCK_MONOTONIC, &b);
    if (rc) return rc;
    ns[i] = (double)(b.tv_sec - a.tv_sec)*1e9 + (double)(b.tv_nsec - a.tv_nsec);
  }
  return 0;
}
