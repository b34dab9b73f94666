/* The recorded series of a run evaluated at compiled speed (urvm_mj/loop/series.py): for every
 * recorded raw sample [t, qpos, qvel, act] and its inputs [tau, volts], the plant is evaluated as
 * Plant.forward evaluates it (qfrc_applied = tau on the arm dofs, ctrl = volts on the thrusters,
 * mj_forward with the urvm.hydro plugin) and the rows of records.record that need that evaluation
 * are written into the caller's arrays: the end-effector position, the thrust of each thruster
 * (MuJoCo's actuator force) and the coupling wrench of Plant.coupling_wrench (eq 3.46-3.49).
 *
 * The coupling wrench is Plant.coupling_wrench's Newton-Euler balance of the arm's bodies: per arm
 * body b, with R its rotation, J its body-frame Jacobian (Fossen order), nu = J qvel and
 * acc = J qacc + Jdot qvel (the body-frame derivative of nu),
 *   f = M_RB acc - coriolis(M_RB, nu) - [m R^T g; c x m R^T g] - fluid,
 *   fluid = -M_A (J qacc + Jdot qvel + w x v_f - a_f) + coriolis(M_A, nu_r) + buoyancy + drag
 * (forces.HydroForces.body_terms with the acceleration term), each f taken to the vehicle CoM in the
 * vehicle frame (X f) and summed; the coupling is minus the sum. The drag is the plugin's own law
 * (written once, in urvm_hydro.c): a probe model the caller builds (loop/series.py) holds one free
 * body per arm body with a drag law, with that body's geoms and urvm: annotations and the plugin
 * on for drag alone; at the identity pose with qvel = the body's nu_r its qfrc_passive is the
 * body-frame drag wrench at the origin. The added-mass and buoyancy parameters are the Python force
 * model's (a row per wet body, laid out as urvm_record_field lists) and the current (v_f, a_f) the
 * one it evaluates at t (a row per sample). tests/loop/test_series.py checks every series against
 * records.record.
 *
 * Reads the model, writes only the data it evaluates (left at the last sample) and the outputs. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define RECORD_ABI 3

enum { USE_ADDED_MASS = 1, USE_BUOYANCY = 4 };

/* the wet-body row (Python builds it by name from urvm_record_field) */
enum { W_MA = 0, W_MF = 36, W_CB = 37, W_SIZE = 40 };

static const struct { const char* name; int offset, size; } FIELDS[] = {
  {"added_mass", W_MA, 36}, {"displaced_mass", W_MF, 1}, {"buoyancy_center", W_CB, 3},
};

int urvm_record_abi(void) { return RECORD_ABI; }
int urvm_record_row_size(void) { return W_SIZE; }

/* name of field i of the wet-body row and its offset and size; NULL past the last */
const char* urvm_record_field(int i, int* offset, int* size) {
  if (i < 0 || i >= (int) (sizeof(FIELDS)/sizeof(FIELDS[0]))) return NULL;
  *offset = FIELDS[i].offset;
  *size = FIELDS[i].size;
  return FIELDS[i].name;
}

static inline void rec_cross(mjtNum r[3], const mjtNum a[3], const mjtNum b[3]) {
  r[0] = a[1]*b[2] - a[2]*b[1];
  r[1] = a[2]*b[0] - a[0]*b[2];
  r[2] = a[0]*b[1] - a[1]*b[0];
}

/* r = A x, A 6x6 row-major */
static inline void rec_mat6(mjtNum r[6], const mjtNum* A, const mjtNum x[6]) {
  for (int i = 0; i < 6; i++) {
    mjtNum s = 0;
    for (int k = 0; k < 6; k++) s += A[6*i + k]*x[k];
    r[i] = s;
  }
}

/* -C(x) x for a 6x6 inertia M (hydro.coriolis_wrench): p = M x, -[w x p_l; v x p_l + w x p_a] */
static void rec_coriolis(mjtNum f[6], const mjtNum* M, const mjtNum x[6]) {
  mjtNum p[6], a[3], b[3], c[3];
  rec_mat6(p, M, x);
  rec_cross(a, x + 3, p);
  rec_cross(b, x, p);
  rec_cross(c, x + 3, p + 3);
  for (int i = 0; i < 3; i++) { f[i] = -a[i]; f[3+i] = -(b[i] + c[i]); }
}

/* forces.HydroForces.body_terms but the drag, summed, plus the acceleration term -M_A J qacc, body frame
 * at the body origin; nur: the body's velocity relative to the water. bias = Jdot qvel (body frame),
 * flow = world (v_f, a_f). */
static void rec_fluid(mjtNum F[6], mjtNum nur[6], const mjtNum* W, const mjtNum R[9], const mjtNum nu[6],
                      const mjtNum bias[6], const mjtNum Jqacc[6], const mjtNum flow[6],
                      const mjtNum g[3], int flags) {
  mjtNum vf[3], af[3], t[6];
  for (int i = 0; i < 3; i++) {
    vf[i] = R[i]*flow[0] + R[3+i]*flow[1] + R[6+i]*flow[2];
    af[i] = R[i]*flow[3] + R[3+i]*flow[4] + R[6+i]*flow[5];
  }
  for (int i = 0; i < 6; i++) { nur[i] = nu[i]; F[i] = 0; }
  for (int i = 0; i < 3; i++) nur[i] -= vf[i];
  if (flags & USE_ADDED_MASS) {
    mjtNum acc[6], wv[3];
    rec_cross(wv, nu + 3, vf);
    for (int i = 0; i < 3; i++) acc[i] = (wv[i] - af[i]) + bias[i];
    for (int i = 3; i < 6; i++) acc[i] = bias[i];
    rec_mat6(t, W + W_MA, acc);
    rec_coriolis(F, W + W_MA, nur);
    for (int i = 0; i < 6; i++) F[i] -= t[i];
  }
  if (flags & USE_BUOYANCY) {
    mjtNum fb[3], mb[3];
    for (int i = 0; i < 3; i++) fb[i] = W[W_MF]*(af[i] - (R[i]*g[0] + R[3+i]*g[1] + R[6+i]*g[2]));
    rec_cross(mb, W + W_CB, fb);
    for (int i = 0; i < 3; i++) { F[i] += fb[i]; F[3+i] += mb[i]; }
  }
  if (flags & USE_ADDED_MASS) {
    rec_mat6(t, W + W_MA, Jqacc);
    for (int i = 0; i < 6; i++) F[i] -= t[i];
  }
}

/* body-frame J x for a world-frame Jacobian pair (jp, jr: 3 x nv) and R: r = [R^T jp x; R^T jr x] */
static void rec_body_frame(mjtNum r[6], const mjtNum R[9], const mjtNum* jp, const mjtNum* jr,
                           const mjtNum* x, int nv) {
  mjtNum wp[3], wr[3];
  for (int i = 0; i < 3; i++) {
    mjtNum sp = 0, sr = 0;
    for (int k = 0; k < nv; k++) { sp += jp[nv*i + k]*x[k]; sr += jr[nv*i + k]*x[k]; }
    wp[i] = sp; wr[i] = sr;
  }
  for (int i = 0; i < 3; i++) {
    r[i] = R[i]*wp[0] + R[3+i]*wp[1] + R[6+i]*wp[2];
    r[3+i] = R[i]*wr[0] + R[3+i]*wr[1] + R[6+i]*wr[2];
  }
}

/* Plant.coupling_wrench but the drag, at the data's evaluated state (see the top of this file), and
 * per arm body its velocity relative to the water (nur_out, 6) and the map X (x_out, 6x6 row-major)
 * of a body-frame wrench at its origin to the vehicle frame at the vehicle CoM. */
static void rec_coupling(const mjModel* m, mjData* d, mjtNum out[6], int vehicle, int narm, const int* arm,
                         const mjtNum* inertia, const int* wet, const mjtNum* rows, const mjtNum flow[6],
                         int flags, mjtNum* jac, mjtNum* nur_out, mjtNum* x_out) {
  int nv = m->nv;
  mjtNum *jp = jac, *jr = jac + 3*nv, *jpd = jac + 6*nv, *jrd = jac + 9*nv;
  const mjtNum *R0 = d->xmat + 9*vehicle, *c0 = d->xipos + 3*vehicle, *g = m->opt.gravity;
  mjtNum total[6] = {0, 0, 0, 0, 0, 0};
  for (int k = 0; k < narm; k++) {
    int b = arm[k];
    const mjtNum* R = d->xmat + 9*b;
    mjtNum nu[6], Jqacc[6], bias[6], acc[6], f[6], t[6], nur[6];
    mj_jacBody(m, d, jp, jr, b);
    mj_jacDot(m, d, jpd, jrd, d->xpos + 3*b, b);
    rec_body_frame(nu, R, jp, jr, d->qvel, nv);
    rec_body_frame(Jqacc, R, jp, jr, d->qacc, nv);
    rec_body_frame(bias, R, jpd, jrd, d->qvel, nv);
    mjtNum wv[3];
    rec_cross(wv, nu + 3, nu);
    for (int i = 0; i < 3; i++) bias[i] -= wv[i];
    for (int i = 0; i < 6; i++) acc[i] = Jqacc[i] + bias[i];
    const mjtNum* M = inertia + 36*k;
    rec_mat6(f, M, acc);
    rec_coriolis(t, M, nu);
    for (int i = 0; i < 6; i++) f[i] -= t[i];
    mjtNum fg[3], mg[3], mass = m->body_mass[b];
    for (int i = 0; i < 3; i++) fg[i] = mass*(R[i]*g[0] + R[3+i]*g[1] + R[6+i]*g[2]);
    rec_cross(mg, m->body_ipos + 3*b, fg);
    for (int i = 0; i < 3; i++) { f[i] -= fg[i]; f[3+i] -= mg[i]; }
    if (wet[k] >= 0) {
      rec_fluid(t, nur, rows + W_SIZE*wet[k], R, nu, bias, Jqacc, flow, g, flags);
      for (int i = 0; i < 6; i++) f[i] -= t[i];
    } else {
      rec_fluid(t, nur, NULL, R, nu, bias, Jqacc, flow, g, 0);
    }
    /* to the vehicle frame at its CoM: A = R0^T R, p = R0^T (x_b - c_0); X = [A 0; [p]x A  A] */
    mjtNum A[9], dp[3], p[3], fl[3], nl[3], pf[3];
    for (int i = 0; i < 3; i++) dp[i] = d->xpos[3*b + i] - c0[i];
    for (int i = 0; i < 3; i++) {
      p[i] = R0[i]*dp[0] + R0[3+i]*dp[1] + R0[6+i]*dp[2];
      for (int j = 0; j < 3; j++) A[3*i + j] = R0[i]*R[j] + R0[3+i]*R[3+j] + R0[6+i]*R[6+j];
    }
    for (int i = 0; i < 3; i++) {
      fl[i] = A[3*i]*f[0] + A[3*i+1]*f[1] + A[3*i+2]*f[2];
      nl[i] = A[3*i]*f[3] + A[3*i+1]*f[4] + A[3*i+2]*f[5];
    }
    rec_cross(pf, p, fl);
    for (int i = 0; i < 3; i++) { total[i] += fl[i]; total[3+i] += nl[i] + pf[i]; }
    memcpy(nur_out + 6*k, nur, 6*sizeof(mjtNum));
    {
      mjtNum* X = x_out + 36*k;
      memset(X, 0, 36*sizeof(mjtNum));
      for (int j = 0; j < 3; j++) {
        mjtNum col[3] = {A[j], A[3+j], A[6+j]}, pc[3];
        rec_cross(pc, p, col);
        for (int i = 0; i < 3; i++) {
          X[6*i + j] = col[i];
          X[6*(3+i) + 3 + j] = col[i];
          X[6*(3+i) + j] = pc[i];
        }
      }
    }
  }
  for (int i = 0; i < 6; i++) out[i] = -total[i];
}

static int rec_finite(const mjtNum* x, int n) {
  for (int i = 0; i < n; i++) if (!isfinite(x[i])) return 0;
  return 1;
}

/* The drag of the arm bodies with a probe (probe_of[k] >= 0: its free body in pm), taken to the
 * vehicle CoM and added to the coupling (f - drag in the balance, minus the sum). 0; 1 if not finite. */
static int rec_drag(const mjModel* pm, mjData* pd, int narm, const int* probe_of, const mjtNum* nur,
                    const mjtNum* X, mjtNum out[6]) {
  for (int k = 0; k < narm; k++) {
    if (probe_of[k] >= 0) memcpy(pd->qvel + 6*probe_of[k], nur + 6*k, 6*sizeof(mjtNum));
  }
  mj_forward(pm, pd);
  if (!rec_finite(pd->qfrc_passive, pm->nv)) return 1;
  for (int k = 0; k < narm; k++) {
    if (probe_of[k] < 0) continue;
    const mjtNum *f = pd->qfrc_passive + 6*probe_of[k], *Xk = X + 36*k;
    for (int i = 0; i < 6; i++) {
      mjtNum s = 0;
      for (int j = 0; j < 6; j++) s += Xk[6*i + j]*f[j];
      out[i] += s;
    }
  }
  return 0;
}

/* Evaluate the nrec samples (rows of `state`: t, qpos, qvel, act; rows of `input`: tau nj, volts nthr;
 * rows of `flow`: the current's world v_f, a_f at t) and write ee (nrec x 3, when ee_site >= 0), thrust
 * (nrec x nthr) and coupling (nrec x 6). arm: the narm arm bodies, inertia their 6x6 rigid inertias
 * (Plant's), wet the index of each one's row in `rows` or -1; pm, pd: the drag probe (NULL: no arm
 * drag) and probe_of each arm body's free body in it or -1. Returns 0; 1 + i when sample i's
 * evaluation is not finite or MuJoCo flagged it (the caller re-evaluates it to raise the Plant's
 * error); -1 out of memory. */
int urvm_record_eval(const mjModel* m, mjData* d, int nrec, const mjtNum* state, const mjtNum* input,
                     const mjtNum* flow, int nj, const int* dof_adr, int nthr, const int* thr_act,
                     int vehicle, int narm, const int* arm, const mjtNum* inertia, const int* wet,
                     const mjtNum* rows, int flags, const mjModel* pm, mjData* pd, const int* probe_of,
                     int ee_site, mjtNum* ee, mjtNum* thrust, mjtNum* coupling) {
  int nq = m->nq, nv = m->nv, na = m->na, width = 1 + nq + nv + na;
  mjtNum* jac = (mjtNum*) malloc((12*nv + 42*narm + 1)*sizeof(mjtNum));
  if (!jac) return -1;
  mjtNum *nur = jac + 12*nv, *X = nur + 6*narm;
  for (int s = 0; s < nrec; s++) {
    const mjtNum *x = state + (size_t) width*s, *u = input + (size_t) (nj + nthr)*s;
    d->time = x[0];
    memcpy(d->qpos, x + 1, nq*sizeof(mjtNum));
    memcpy(d->qvel, x + 1 + nq, nv*sizeof(mjtNum));
    memcpy(d->act, x + 1 + nq + nv, na*sizeof(mjtNum));
    memset(d->qfrc_applied, 0, nv*sizeof(mjtNum));
    for (int j = 0; j < nj; j++) d->qfrc_applied[dof_adr[j]] = u[j];
    memset(d->ctrl, 0, m->nu*sizeof(mjtNum));
    for (int k = 0; k < nthr; k++) d->ctrl[thr_act[k]] = u[nj + k];
    int warned = d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_INERTIA].number;
    mj_forward(m, d);
    if (d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_INERTIA].number != warned
        || !rec_finite(d->qacc, nv) || !rec_finite(d->act_dot, na) || !rec_finite(d->actuator_force, m->nu)) {
      free(jac);
      return 1 + s;
    }
    if (ee_site >= 0) memcpy(ee + 3*s, d->site_xpos + 3*ee_site, 3*sizeof(mjtNum));
    for (int k = 0; k < nthr; k++) thrust[(size_t) nthr*s + k] = d->actuator_force[thr_act[k]];
    rec_coupling(m, d, coupling + 6*s, vehicle, narm, arm, inertia, wet, rows, flow + 6*s, flags, jac, nur, X);
    if (pm && rec_drag(pm, pd, narm, probe_of, nur, X, coupling + 6*s)) {
      free(jac);
      return 1 + s;
    }
  }
  free(jac);
  return 0;
}
