/* urvm_control: one update of the station-keeping controller in C (thesis ch. 6), the compiled twin
 * of urvm_mj/control (station_keeper.py, smc.py, allocation.py, thruster_law.py, newton_euler.py)
 * on the controller's own model (urvm_model.h: kinematics, ABA, RNEA, built once per controller).
 * The Python code is the readable reference and the oracle of tests/control/test_compiled_keeper.py;
 * the comments here name the equations, the Python docstrings explain them.
 *
 * Everything comes from urvm_mj/control/compiled_keeper.py as flat double arrays (no parsing here),
 * packed by the layout tables (urvm_layout.h): the model (urvm_mj.model.Model of the estimated
 * description, records M_* of urvm_model.h) and the controller (gains, allocation tables, thruster
 * parameters, header C_* below; the laws are urvm_laws.h's). One update:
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

#include "urvm_control.h"
#include "urvm_laws.h"
#include "urvm_layout.h"
#include "urvm_math.h"
#include "urvm_model.h"
#include "urvm_state.h"

#define CTL_ABI URVM_MODEL_ABI   /* one number for the model and the controller buffers */

/* ---- the model passes on a packed buffer, a model built per call (tests: compiled = Python) ------- */
int urvm_ctl_abi(void) { return CTL_ABI; }
int urvm_ctl_model_record(void) { return M_REC; }

/* state: [eta 6, nu 6, q n, qd n, tau n, vf 3, af 3]; out: [nu_dot 6, qdd n, coupling 6, I0 36].
 * Returns 0, 1 bad buffer, 2 singular, -1 out of memory. */
int urvm_ctl_aba(const double* mbuf, int mlen, const double* st, double* out) {
  int nb = (int)mbuf[MH_NB];
  if (nb < 1 || nb > 100000) return 1;
  double* work = malloc((urvm_model_work_doubles(nb) + 36)*sizeof(double));
  if (!work) return -1;
  UrvmModel m;
  int rc = 1;
  int piv[6];
  if (!urvm_model_init(&m, mbuf, mlen, work)) {
    int n = m.n;
    urvm_model_kinematics(&m, st, st + 6, st + 12, st + 12 + n, st + 12 + 3*n, st + 15 + 3*n, 1);
    double* scratch = work + urvm_model_work_doubles(nb);
    rc = urvm_model_aba(&m, st + 12 + 2*n, out, out + 6, out + 6 + n, out + 12 + n, scratch, piv) ? 2 : 0;
  }
  free(work);
  return rc;
}

/* state: [eta 6, nu 6, q n, qd n, nu_dot 6, qdd n, vf 3, af 3]; with_base 0/1 (base_only_reaction);
 * out: [wrench 6, tau n, coupling 6]. */
int urvm_ctl_rnea(const double* mbuf, int mlen, const double* st, int with_base, double* out) {
  int nb = (int)mbuf[MH_NB];
  if (nb < 1 || nb > 100000) return 1;
  double* work = malloc(urvm_model_work_doubles(nb)*sizeof(double));
  if (!work) return -1;
  UrvmModel m;
  int rc = 1;
  if (!urvm_model_init(&m, mbuf, mlen, work)) {
    int n = m.n;
    const double* tail = st + 12 + 2*n;
    urvm_model_kinematics(&m, st, st + 6, st + 12, st + 12 + n, tail + 6 + n, tail + 9 + n, with_base);
    urvm_model_rnea(&m, tail, tail + 6, with_base, out, out + 6, out + 6 + n);
    if (!with_base) memset(out, 0, 6*sizeof(double));
    rc = 0;
  }
  free(work);
  return rc;
}

/* ---- Healey loads (urvm_healey_loads of urvm_laws.h, eq 4.31-4.40) ---------------------------
 * Per thruster the URVM_H_N block: HealeyParams.ORDER, then sin(pi - 2 pitch), cos(pi - 2 pitch) as
 * numpy computed them (copied, not recomputed by libm, so the bits are Python's). */
void urvm_ctl_loads(const double* P, double rho, int count, const double* om, const double* ua, double* thrust,
                    double* tau_l) {
  UrvmHealey H;
  memcpy(H.p, P, sizeof H.p);
  for (int i = 0; i < count; i++) urvm_healey_loads(&H, rho, om[i], ua[i], thrust + i, tau_l + i);
}

/* g1^-1 (eq 6.43) as control.thruster_law.thrust_inverse, for all h thrusters: per thruster the
 * bracket [0, +-omega_max] on the side g1(0) - thrust points to, then Illinois iterations until
 * |g1 - thrust| <= tol (1 + |thrust|). The thrusters iterate side by side, a converged one frozen (as
 * the vectorised Python code does), so each follows exactly its own sequence and the independent
 * evaluations overlap in the CPU. status[j]: 0 ok, 1 not finite, 2 unreachable, 3 no convergence. */
static void thrust_inverse(const UrvmHealey* thr, int h, double rho, const double* T, const double* ua,
                           double omega_max, double tol, int max_iter, double* out, int* status) {
  double a[16], b[16], fa[16], fb[16], tolf[16];
  int active[16];
  for (int j = 0; j < h; j++) {
    const UrvmHealey* P = thr + j;
    double g, dummy;
    active[j] = 0;
    status[j] = 0;
    out[j] = 0.0;
    if (!isfinite(T[j]) || !isfinite(ua[j])) { status[j] = 1; continue; }
    urvm_healey_loads(P, rho, 0.0, ua[j], &g, &dummy);
    fa[j] = g - T[j];
    a[j] = 0.0;
    b[j] = (fa[j] < 0.0 ? 1.0 : -1.0)*omega_max;
    urvm_healey_loads(P, rho, b[j], ua[j], &g, &dummy);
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
      urvm_healey_loads(thr + j, rho, cc, ua[j], &g, &dummy);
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
  C_OFF_THR = 22,     /* h x [position 3, direction 3, gain, URVM_H_N healey] */
  C_OFF_ORDER = 23,   /* h: thruster indices in the order thrust_inverse meets them (groups) */
  C_OFF_LAM = 24,     /* Lambda 6 x h */
  C_OFF_LIMITS = 25,  /* lo h, hi h */
  C_OFF_EVEN = 26,    /* 2 x [row, i0, i1, Ainv 4] */
  C_OFF_PINV = 27,    /* h x 6 pinv(Lambda); with limits (2^h) x (h x 6), pinv(Lambda[:, free]) per free mask */
  C_LEN = 28,
  G_REC = 8, T_REC = 7 + URVM_H_N
};

/* the layout tables of the controller buffer and state (urvm_layout.h; Python packs and reads by them) */
static const UrvmLayoutField ctl_header_fields[] = {
  URVM_DFIELD("abi", C_ABI, 1), URVM_DFIELD("kind", C_KIND, 1), URVM_DFIELD("inertia", C_INERTIA, 1),
  URVM_DFIELD("period", C_PERIOD, 1), URVM_DFIELD("nd", C_ND, 1), URVM_DFIELD("h", C_H, 1),
  URVM_DFIELD("alloc", C_ALLOC, 1), URVM_DFIELD("has_limits", C_HAS_LIMITS, 1),
  URVM_DFIELD("has_vlim", C_HAS_VLIM, 1), URVM_DFIELD("vlim", C_VLIM, 1), URVM_DFIELD("rho", C_RHO, 1),
  URVM_DFIELD("omega_max", C_OMEGA_MAX, 1), URVM_DFIELD("tol", C_TOL, 1), URVM_DFIELD("max_iter", C_MAX_ITER, 1),
  URVM_DFIELD("has_target", C_HAS_TARGET, 1), URVM_DFIELD("target", C_TARGET, 6),
  URVM_DFIELD("off_gains", C_OFF_GAINS, 1), URVM_DFIELD("off_thr", C_OFF_THR, 1),
  URVM_DFIELD("off_order", C_OFF_ORDER, 1), URVM_DFIELD("off_lam", C_OFF_LAM, 1),
  URVM_DFIELD("off_limits", C_OFF_LIMITS, 1), URVM_DFIELD("off_even", C_OFF_EVEN, 1),
  URVM_DFIELD("off_pinv", C_OFF_PINV, 1),
};
const UrvmLayout urvm_layout_ctl_header = URVM_ROW_LAYOUT("ctl_header", C_LEN, 0, 0, ctl_header_fields);
static const UrvmLayoutField ctl_gain_fields[] = {
  URVM_DFIELD("idx", 0, 1), URVM_DFIELD("lam", 1, 1), URVM_DFIELD("eta", 2, 1), URVM_DFIELD("phi", 3, 1),
  URVM_DFIELD("F", 4, 1), URVM_DFIELD("F_rel", 5, 1), URVM_DFIELD("beta", 6, 1), URVM_DFIELD("inertia_hat", 7, 1),
};
const UrvmLayout urvm_layout_ctl_gain = URVM_ROW_LAYOUT("ctl_gain", G_REC, 0, 0, ctl_gain_fields);
static const UrvmLayoutField ctl_thruster_fields[] = {
  URVM_DFIELD("position", 0, 3), URVM_DFIELD("direction", 3, 3), URVM_DFIELD("gain", 6, 1),
  URVM_DFIELD("healey", 7, URVM_H_N),
};
const UrvmLayout urvm_layout_ctl_thruster = URVM_ROW_LAYOUT("ctl_thruster", T_REC, 0, 0, ctl_thruster_fields);
/* urvm_ctl_get_state / set_state (h thrusters; the diagnostics to the end, urvm_ctl_diag_size) */
static const UrvmLayoutField ctl_state_fields[] = {
  URVM_DFIELD("has_t0", 0, 1), URVM_DFIELD("t0", 1, 1), URVM_DFIELD("has_target", 2, 1),
  URVM_DFIELD("target", 3, 6), URVM_DFIELD("k", 9, 1), URVM_DFIELD("has_t", 10, 1), URVM_DFIELD("t_obs", 11, 1),
  URVM_DFIELD_NH("ua", 12, 0, 0, 0, 0, 1), URVM_DFIELD_NH("tau_d", 12, 0, 1, 0, 0, 1),
  URVM_DFIELD_NH("u0", 12, 0, 2, 0, 0, 1), URVM_DFIELD_NH("has_volts", 12, 0, 3, 1, 0, 0),
  URVM_DFIELD_NH("volts", 13, 0, 3, 0, 0, 1), URVM_DFIELD_NH("diag", 13, 0, 4, -1, 0, 0),
};
const UrvmLayout urvm_layout_ctl_state = URVM_ROW_LAYOUT("ctl_state", 13, 0, 4, ctl_state_fields);

/* diagnostics layout: s nd, k nd, f_hat 6, error_body 6, wrench 6, thrust h, ua h, omega_d h, volts h,
 * I0 36 (aba) / M_v^-1 (newton-euler), qdd n, W 6 (newton-euler: wrench at zero vehicle acceleration) */
typedef struct {
  UrvmModel m;
  const double* cfg;
  int kind, inertia, nd, h, n, alloc, has_limits, has_vlim, max_iter;
  double period, vlim, rho, omega_max, tol;
  const double *gains, *thr, *lam, *lo, *hi, *even, *pinv;
  int order[64];
  UrvmHealey healey[16];             /* each thruster's block of thr, copied once */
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

/* the diagnostics as Python reads them (dims n joints, h thrusters, d = nd sliding-mode DOFs; the
 * names are StationKeeper.last's), the same offsets as diag_layout() below */
static const UrvmLayoutField ctl_diag_fields[] = {
  URVM_DFIELD_NHD("s", 0, 0, 0, 0, 0, 0, 0, 1), URVM_DFIELD_NHD("k", 0, 0, 0, 1, 0, 0, 0, 1),
  URVM_DFIELD_NHD("f_hat", 0, 0, 0, 2, 6, 0, 0, 0), URVM_DFIELD_NHD("error_body", 6, 0, 0, 2, 6, 0, 0, 0),
  URVM_DFIELD_NHD("wrench_cmd", 12, 0, 0, 2, 6, 0, 0, 0), URVM_DFIELD_NHD("thrust_cmd", 18, 0, 0, 2, 0, 0, 1, 0),
  URVM_DFIELD_NHD("ua_est", 18, 0, 1, 2, 0, 0, 1, 0), URVM_DFIELD_NHD("omega_d", 18, 0, 2, 2, 0, 0, 1, 0),
  URVM_DFIELD_NHD("voltage", 18, 0, 3, 2, 0, 0, 1, 0), URVM_DFIELD_NHD("inv", 18, 0, 4, 2, 36, 0, 0, 0),
  URVM_DFIELD_NHD("qdd", 54, 0, 4, 2, 0, 1, 0, 0), URVM_DFIELD_NHD("W", 54, 1, 4, 2, 6, 0, 0, 0),
};
const UrvmLayout urvm_layout_ctl_diag = URVM_ROW_LAYOUT_NHD("ctl_diag", 60, 1, 4, 2, ctl_diag_fields);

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
  if (mlen < MH_LEN || clen < C_LEN || (int)cbuf[C_ABI] != CTL_ABI) return NULL;
  int nb = (int)mbuf[MH_NB];
  int nd = (int)cbuf[C_ND], h = (int)cbuf[C_H], n = nb - 1;
  if (nb < 1 || nb > 100000 || nd < 0 || nd > 6 || h < 1 || h > 16) return NULL;
  DiagLayout L = diag_layout(nd, h, n);
  int nmax = n > 6 ? n : 6;
  size_t nscr = (size_t)nmax*nmax + (size_t)(n + 1)*(6 + n) + 8*(size_t)nmax + 64;
  size_t ndbl = urvm_model_work_doubles(nb) + 4*(size_t)h + (size_t)L.len + nscr;
  Ctl* c = calloc(1, sizeof(Ctl) + ndbl*sizeof(double) + (size_t)nmax*sizeof(int) + 16);
  if (!c) return NULL;
  c->mbuf = malloc((size_t)mlen*sizeof(double));
  c->cbuf = malloc((size_t)clen*sizeof(double));
  if (!c->mbuf || !c->cbuf) { urvm_ctl_free(c); return NULL; }
  memcpy(c->mbuf, mbuf, (size_t)mlen*sizeof(double));
  memcpy(c->cbuf, cbuf, (size_t)clen*sizeof(double));
  double* w = (double*)(c + 1);
  if (urvm_model_init(&c->m, c->mbuf, mlen, w)) { urvm_ctl_free(c); return NULL; }
  w += urvm_model_work_doubles(nb);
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
  for (int j = 0; j < h; j++) memcpy(c->healey[j].p, c->thr + T_REC*j + 7, sizeof c->healey[j].p);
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
  return urvm_healey_inflow_dot(&c->healey[j], ua, c->u0[j], c->tau_d[j]);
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
  UrvmModel* m = &c->m;
  int n = m->n;
  double z6[6] = {0}, zero3[3] = {0};
  double* zq = c->scr;          /* n zeros, then tau scratch */
  double* tq = zq + n;
  for (int i = 0; i < n; i++) zq[i] = 0.0;
  /* the reference configuration, at rest, in still water: zq doubles as q = qd = 0 */
  urvm_model_kinematics(m, z6, z6, zq, zq, zero3, zero3, 1);
  double M[36], base[6], w[6], cw[6];
  urvm_model_rnea(m, z6, zq, 1, w, tq, cw);
  for (int j = 0; j < 6; j++) base[j] = w[j] + cw[j];
  for (int k = 0; k < 6; k++) {
    double e[6] = {0};
    e[k] = 1.0;
    urvm_model_rnea(m, e, zq, 1, w, tq, cw);
    for (int j = 0; j < 6; j++) M[6*j + k] = (w[j] + cw[j]) - base[j];
  }
  double Ms[36];
  for (int i = 0; i < 6; i++) for (int j = 0; j < 6; j++) Ms[6*i + j] = 0.5*(M[6*i + j] + M[6*j + i]);
  if (lu_inverse(Ms, c->Mv_inv, 6, tq + n, c->piv)) return 1;
  c->have_mv = 1;
  return 0;
}

static int ne_acceleration(Ctl* c, const double* eta, const double* nu, const double* q, const double* qd,
                           const double* tau, const double* vf, const double* af, double f_hat[6], double* qdd,
                           double W[6]) {
  UrvmModel* m = &c->m;
  int n = m->n;
  if (!c->have_mv && ne_vehicle_inertia(c)) return 1;
  urvm_model_kinematics(m, eta, nu, q, qd, vf, af, 1);
  double* zq = c->scr;
  double* tau0 = zq + n;
  double* dT = tau0 + n;           /* n x n, column j at dT[j*n ..] */
  double* dW = dT + (size_t)n*n;   /* n x 6 */
  double* lu = dW + (size_t)6*n;   /* n x n */
  double* rhs = lu + (size_t)n*n;
  double z6[6] = {0}, W0[6], cw[6], Wj[6];
  for (int i = 0; i < n; i++) zq[i] = 0.0;
  urvm_model_rnea(m, z6, zq, 1, W0, tau0, cw);
  for (int j = 0; j < n; j++) {
    zq[j] = 1.0;
    double* col = dT + (size_t)j*n;
    urvm_model_rnea(m, z6, zq, 1, Wj, col, cw);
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
  thrust_inverse(c->healey, h, c->rho, thrust, ua, c->omega_max, c->tol, c->max_iter, wd, status);
  for (int o = 0; o < h; o++) {     /* the first failure in the order the Python groups meet them */
    int j = c->order[o];
    if (status[j]) { c->err_index = j; return status[j] + 1; }
  }
  double* v = dg + L.volts;
  for (int j = 0; j < h; j++) {
    const double* T = c->thr + T_REC*j;
    const double* P = c->healey[j].p;
    double g1, g2;
    urvm_healey_loads(&c->healey[j], c->rho, omega[j], ua[j], &g1, &g2);
    /* eq 6.44-6.45 with r/k_m = kh/k2 and k_b = k1/k2 (b_m = 0, eq 4.29) */
    double vj = (P[URVM_H_KH]/P[URVM_H_K2])*(g2 + T[6]*(omega[j] - wd[j])) + (P[URVM_H_K1]/P[URVM_H_K2])*wd[j];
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
  double R[9], e[6];
  euler_to_rotation(R, eta + 3);
  urvm_pose_error(e, eta, c->target, R);
  double zero3[3] = {0, 0, 0};
  const double* cvf = has_cur ? vf : zero3;
  const double* caf = has_cur ? af : zero3;
  double f_hat[6];
  double* inv = dg + L.inv;
  if (c->kind == 0) {
    double I0[36];
    urvm_model_kinematics(&c->m, eta, nu, q, qd, cvf, caf, 1);
    if (urvm_model_aba(&c->m, tau, f_hat, NULL, NULL, c->inertia ? I0 : NULL, c->scr, c->piv)) return 5;
    if (c->inertia && lu_inverse(I0, inv, 6, c->scr, c->piv)) return 5;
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
    if (nd && lu_solve_copy(B, a_c, x, nd, c->scr, c->piv)) return 5;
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
