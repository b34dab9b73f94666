/* urvm_centralized: one CentralizedSMC update in C (thesis Appendix F, eq F.1-F.16), the compiled twin
 * of urvm_mj/control/centralized.py (its docstrings explain the law; assumptions A33-A37 of
 * docs/assumptions.md). The Python code is the reference and the oracle of
 * tests/control/test_compiled_centralized.py. The reference (the IK of redundancy.py) and the
 * zero-order hold stay in Python; this is the update between them:
 *
 *   h     = RNEA at zero acceleration, current included, vehicle rows at the origin
 *   M_hat = CRBA on the same transforms (assumption A33: the rows and order of crba)
 *   C s   = sum_i J_i^T [I^H_i J_dot_i s + (crf(v_i) I^c_i + I^c_i crm(v_i)) J_i s]  (coriolis_matrix
 *           times a vector, by an outward/inward recursion: the Jacobians are never formed)
 *   e, s, r_dot (eq F.2-F.6, assumption A34); the bracket of eq F.16 with the free DOFs eliminated by
 *   the Schur complement (assumption A36); u = B_red^+ d (minimum norm: B^T (B B^T)^-1 d);
 *   thrust limit by scaling, joint torques re-solved with the vehicle free, torque clip (A36);
 *   thrusts -> voltages by the compiled thruster driver (urvm_ctl_drive of urvm_control.c).
 *
 * The model (joint placement, bias, RNEA, CRBA) is the station keeper's, urvm_model.h, built once
 * per controller: only the Coriolis product below is this law's own. No global mutable state: one
 * heap block per controller.
 */
#define _POSIX_C_SOURCE 200809L   /* clock_gettime under -std=c11 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "urvm_centralized.h"
#include "urvm_control.h"
#include "urvm_layout.h"
#include "urvm_math.h"
#include "urvm_model.h"

#define CEN_ABI 1

/* controller buffer: header, then the tables in this order (sizes from the header) */
enum { CC_ABI = 0, CC_N = 1, CC_NV = 2 /* vehicle inputs: h thrusters or 6 */, CC_WRENCH = 3, CC_NC = 4,
       CC_NF = 5, CC_KAPPA = 6, CC_HAS_TLIM = 7, CC_TLIM = 8, CC_HAS_QLIM = 9, CC_QLIM = 10,
       CC_PASSIVE = 11, CC_LEN = 12 };
/* the layout table of the controller buffer's header (urvm_layout.h; Python packs by it) */
static const UrvmLayoutField cen_header_fields[] = {
  URVM_DFIELD("abi", CC_ABI, 1), URVM_DFIELD("n", CC_N, 1), URVM_DFIELD("nv", CC_NV, 1),
  URVM_DFIELD("wrench", CC_WRENCH, 1), URVM_DFIELD("nc", CC_NC, 1), URVM_DFIELD("nf", CC_NF, 1),
  URVM_DFIELD("kappa", CC_KAPPA, 1), URVM_DFIELD("has_tlim", CC_HAS_TLIM, 1), URVM_DFIELD("tlim", CC_TLIM, 1),
  URVM_DFIELD("has_qlim", CC_HAS_QLIM, 1), URVM_DFIELD("qlim", CC_QLIM, 1), URVM_DFIELD("passive", CC_PASSIVE, 1),
};
const UrvmLayout urvm_layout_cen_header = URVM_ROW_LAYOUT("cen_header", CC_LEN, 0, 0, cen_header_fields);
/* tables: controlled nc, free nf, upsilon nc, k_s nc, phi nc, B (6+n) x (nv+n), armature n, damping n,
 * stiffness n, springref n, Lam 6 x nv (the CoM thruster map, for the wrench output) */

/* return codes */
enum { CEN_OK = 0, CEN_NONFINITE = 2, CEN_SINGULAR = 3, CEN_RANK = 5, CEN_DRIVER = 10 };

typedef struct {
  int nb, n, N, nv, nu, wrench, nc, nf, has_tlim, has_qlim, passive, coriolis, mlen;
  double kappa, tlim, qlim, com0[3];
  const double *rec, *ctl, *fre, *ups, *ks, *phi, *B, *arm, *damp, *stiff, *sref, *lam;
  int *cidx, *fidx, *jidx, *allidx, *piv;
  UrvmModel m;                       /* the model, built once (urvm_model.h) */
  /* per body */
  double *a, *ad, *f;
  /* per update */
  double *H, *h, *w, *s, *sr, *rdot, *e, *acc, *sat, *ksv, *Y, *Mr, *wr, *Br, *d, *G, *y, *u, *tmp, *ro;
  double* mbuf;
  double* cbuf;
} Cen;

/* out (N) = C(q, zeta) x for the parametrisation of coriolis_matrix: outward J_i x and J_dot_i x
 * (J_i = X_i J_parent + S_i e_i, J_dot_i = X_i J_dot_parent - crm(v_rel) X_i J_parent), the body
 * wrenches, then the inward sum of J_i^T f_i. */
static void coriolis_times(Cen* c, const double* x, double* out) {
  const UrvmModel* m = &c->m;
  int nb = c->nb;
  memcpy(c->a, x, 6*sizeof(double));
  memset(c->ad, 0, 6*sizeof(double));
  for (int i = 0; i < nb; i++) {
    const double* r = c->rec + (size_t)i*M_REC;
    const double* vi = m->v + 6*i;
    double *ai = c->a + 6*i, *adi = c->ad + 6*i;
    if (i > 0) {
      int p = (int)r[M_PARENT];
      const double *E = m->E + 9*i, *P = m->P + 3*i;
      double Xa[6], Xad[6], Xv[6], vrel[6], cr[6];
      x_motion(Xa, E, P, c->a + 6*p);
      x_motion(Xad, E, P, c->ad + 6*p);
      x_motion(Xv, E, P, m->v + 6*p);
      for (int k = 0; k < 6; k++) vrel[k] = vi[k] - Xv[k];
      crm(cr, vrel, Xa);
      for (int k = 0; k < 6; k++) { ai[k] = Xa[k] + r[M_S + k]*x[5 + i]; adi[k] = Xad[k] - cr[k]; }
    }
    const double* IH = r + M_IH;
    const double* Ic = (c->coriolis && r[M_HYDRO] != 0.0) ? IH : r + M_I;
    double t1[6], t2[6], t3[6], t4[6];
    mat6_vec(t1, IH, adi);
    mat6_vec(t2, Ic, ai);
    crf(t3, vi, t2);
    crm(t2, vi, ai);
    mat6_vec(t4, Ic, t2);
    for (int k = 0; k < 6; k++) c->f[6*i + k] = t1[k] + t3[k] + t4[k];
  }
  for (int i = nb - 1; i > 0; i--) {
    const double* r = c->rec + (size_t)i*M_REC;
    double* fi = c->f + 6*i;
    double T[6];
    out[5 + i] = dot6(r + M_S, fi);
    xt_force(T, m->E + 9*i, m->P + 3*i, fi);
    double* fp = c->f + 6*(int)r[M_PARENT];
    for (int k = 0; k < 6; k++) fp[k] += T[k];
  }
  memcpy(out, c->f, 6*sizeof(double));
}

/* ---- the law -------------------------------------------------------------------------------- */
/* The bracket of eq F.16 on `rows` (nr) with the `free` DOFs (nf) eliminated (_reduced): d (nr) and
 * B_red (nr x nu) into c->d, c->Br. w = h + C s_rows. 1 if M_ff is singular. */
static int demand(Cen* c, const int* rows, int nr, const int* fr, int nf) {
  int N = c->N, nu = c->nu;
  memset(c->sr, 0, (size_t)N*sizeof(double));
  for (int k = 0; k < nr; k++) c->sr[rows[k]] = c->s[rows[k]];
  coriolis_times(c, c->sr, c->w);
  for (int k = 0; k < N; k++) c->w[k] += c->h[k];
  double *Mr = c->Mr, *wr = c->wr, *Br = c->Br;
  for (int i = 0; i < nr; i++) {
    for (int j = 0; j < nr; j++) Mr[nr*i + j] = c->H[N*rows[i] + rows[j]];
    wr[i] = c->w[rows[i]];
    memcpy(Br + (size_t)nu*i, c->B + (size_t)nu*rows[i], (size_t)nu*sizeof(double));
  }
  if (nf) {
    /* Y = M_ff^-1 M_fr (nf x nr); K = Y^T */
    double* LU = c->G;
    for (int i = 0; i < nf; i++) for (int j = 0; j < nf; j++) LU[nf*i + j] = c->H[N*fr[i] + fr[j]];
    if (lu_factor(LU, c->piv, nf)) return 1;
    double* col = c->y;
    for (int j = 0; j < nr; j++) {
      for (int i = 0; i < nf; i++) col[i] = c->H[N*fr[i] + rows[j]];
      lu_solve(LU, c->piv, nf, col);
      for (int i = 0; i < nf; i++) c->Y[nr*i + j] = col[i];
    }
    for (int i = 0; i < nr; i++) {
      for (int j = 0; j < nr; j++) {
        double s = 0;
        for (int k = 0; k < nf; k++) s += c->Y[nr*k + i]*c->H[N*fr[k] + rows[j]];
        Mr[nr*i + j] -= s;
      }
      double s = 0;
      for (int k = 0; k < nf; k++) s += c->Y[nr*k + i]*c->w[fr[k]];
      wr[i] -= s;
      for (int j = 0; j < nu; j++) {
        double b = 0;
        for (int k = 0; k < nf; k++) b += c->Y[nr*k + i]*c->B[(size_t)nu*fr[k] + j];
        Br[(size_t)nu*i + j] -= b;
      }
    }
  }
  for (int i = 0; i < nr; i++) {
    double s = 0;
    for (int j = 0; j < nr; j++) s += Mr[nr*i + j]*c->acc[rows[j]];
    c->d[i] = s + wr[i] + c->ksv[rows[i]]*c->sat[rows[i]];
  }
  return 0;
}

int urvm_cen_abi(void) { return CEN_ABI; }

void urvm_cen_free(void* handle) {
  Cen* c = handle;
  if (!c) return;
  free(c->mbuf);
  free(c->cbuf);
  free(c);
}

/* A controller from the packed model (urvm_control.c's layout) and controller buffers (copied);
 * NULL on a bad or inconsistent buffer or out of memory. */
void* urvm_cen_new(const double* mbuf, int mlen, const double* cbuf, int clen) {
  if (mlen < MH_LEN || (int)mbuf[MH_ABI] != URVM_MODEL_ABI) return NULL;
  if (clen < CC_LEN || (int)cbuf[CC_ABI] != CEN_ABI) return NULL;
  int nb = (int)mbuf[MH_NB], ng = (int)mbuf[MH_NGAUSS];
  int n = (int)cbuf[CC_N], nv = (int)cbuf[CC_NV], nc = (int)cbuf[CC_NC], nf = (int)cbuf[CC_NF];
  if (nb < 1 || nb > 10000 || n != nb - 1 || ng < 1 || mlen != MH_LEN + nb*M_REC) return NULL;
  int N = 6 + n, nu = nv + n;
  if (nv < 1 || nv > 64 || nc < n || nc > N || nf < 0 || nc + nf != N) return NULL;
  long want = CC_LEN + 3L*nc + nc + nf + (long)N*nu + 4L*n + 6L*nv;
  if (clen != want) return NULL;
  size_t nbd = (size_t)nb*(6 + 6 + 6) + urvm_model_work_doubles(nb), nn = (size_t)N*N, nnu = (size_t)N*nu;
  size_t ndbl = nbd + 5*nn + 2*nnu + 20*(size_t)N + (size_t)nu + 2*(size_t)nb*36 + 64;
  size_t nint = 5*(size_t)N + 8;
  Cen* c = calloc(1, sizeof(Cen) + ndbl*sizeof(double) + nint*sizeof(int));
  if (!c) return NULL;
  c->mbuf = malloc((size_t)mlen*sizeof(double));
  c->cbuf = malloc((size_t)clen*sizeof(double));
  if (!c->mbuf || !c->cbuf) { urvm_cen_free(c); return NULL; }
  memcpy(c->mbuf, mbuf, (size_t)mlen*sizeof(double));
  memcpy(c->cbuf, cbuf, (size_t)clen*sizeof(double));
  const double* cf = c->cbuf;
  c->nb = nb; c->n = n; c->N = N; c->nv = nv; c->nu = nu; c->nc = nc; c->nf = nf; c->mlen = mlen;
  c->wrench = cf[CC_WRENCH] != 0.0; c->kappa = cf[CC_KAPPA];
  c->has_tlim = cf[CC_HAS_TLIM] != 0.0; c->tlim = cf[CC_TLIM];
  c->has_qlim = cf[CC_HAS_QLIM] != 0.0; c->qlim = cf[CC_QLIM]; c->passive = cf[CC_PASSIVE] != 0.0;
  c->coriolis = c->mbuf[MH_CORIOLIS] != 0.0;
  memcpy(c->com0, c->mbuf + MH_COM0, sizeof c->com0);
  c->rec = c->mbuf + MH_LEN;
  const double* t = cf + CC_LEN;
  c->ctl = t; t += nc; c->fre = t; t += nf; c->ups = t; t += nc; c->ks = t; t += nc; c->phi = t; t += nc;
  c->B = t; t += (size_t)N*nu; c->arm = t; t += n; c->damp = t; t += n; c->stiff = t; t += n;
  c->sref = t; t += n; c->lam = t;
  double* w = (double*)(c + 1);
  if (urvm_model_init(&c->m, c->mbuf, mlen, w)) { urvm_cen_free(c); return NULL; }
  w += urvm_model_work_doubles(nb);
  c->a = w; w += 6*(size_t)nb; c->ad = w; w += 6*(size_t)nb; c->f = w; w += 6*(size_t)nb;
  c->H = w; w += nn; c->Y = w; w += nn; c->Mr = w; w += nn; c->G = w; w += nn; c->Br = w; w += nnu;
  c->tmp = w; w += nnu + 2*(size_t)nb*36 + nn;
  c->h = w; w += N; c->w = w; w += N; c->s = w; w += N; c->sr = w; w += N; c->rdot = w; w += N;
  c->e = w; w += N; c->acc = w; w += N; c->sat = w; w += N; c->ksv = w; w += N; c->wr = w; w += N;
  c->d = w; w += N; c->y = w; w += N; c->u = w; w += nu;
  c->ro = w; w += (size_t)N + 12;
  int* ip = (int*)w;
  c->cidx = ip; ip += N; c->fidx = ip; ip += N; c->jidx = ip; ip += N; c->allidx = ip; ip += N; c->piv = ip;
  unsigned char seen[4096];
  if (N > 4096) { urvm_cen_free(c); return NULL; }
  memset(seen, 0, (size_t)N);
  for (int k = 0; k < nc + nf; k++) {
    int idx = (int)(k < nc ? c->ctl[k] : c->fre[k - nc]);
    if (idx < 0 || idx >= N || seen[idx]) { urvm_cen_free(c); return NULL; }
    seen[idx] = 1;
    if (k < nc) c->cidx[k] = idx; else c->fidx[k - nc] = idx;
  }
  for (int k = 0; k < n; k++) c->jidx[k] = 6 + k;
  for (int k = 0; k < 6; k++) c->allidx[k] = k;
  for (int i = 1; i < nb; i++) {
    int p = (int)c->rec[(size_t)i*M_REC + M_PARENT];
    if (p < 0 || p >= i) { urvm_cen_free(c); return NULL; }
  }
  return c;
}

/* Output layout (doubles): s nc, error N, demand nc, u nu (before the limits), tau n, vehicle input
 * nv (thrusts after the limit, or the CoM wrench), wrench 6 (Lam thrust, or the wrench), volts nv
 * (thrusters) */
/* its layout table (dims n joints, h = nv vehicle inputs, d = nc controlled DOFs; volts: the tail) */
static const UrvmLayoutField cen_output_fields[] = {
  URVM_DFIELD_NHD("s", 0, 0, 0, 0, 0, 0, 0, 1), URVM_DFIELD_NHD("error", 0, 0, 0, 1, 6, 1, 0, 0),
  URVM_DFIELD_NHD("demand", 6, 1, 0, 1, 0, 0, 0, 1), URVM_DFIELD_NHD("u", 6, 1, 0, 2, 0, 1, 1, 0),
  URVM_DFIELD_NHD("tau", 6, 2, 1, 2, 0, 1, 0, 0), URVM_DFIELD_NHD("vehicle", 6, 3, 1, 2, 0, 0, 1, 0),
  URVM_DFIELD_NHD("wrench", 6, 3, 2, 2, 6, 0, 0, 0), URVM_DFIELD_NHD("voltage", 12, 3, 2, 2, -1, 0, 0, 0),
};
const UrvmLayout urvm_layout_cen_output = URVM_ROW_LAYOUT_NHD("cen_output", 12, 3, 2, 2, cen_output_fields);

int urvm_cen_out_size(const void* handle) {
  const Cen* c = handle;
  return 2*c->nc + c->N + c->nu + c->n + c->nv + 6 + (c->wrench ? 0 : c->nv);
}
int urvm_cen_in_size(const void* handle) {
  const Cen* c = handle;
  return 1 + 12 + 2*c->n + (c->wrench ? 0 : c->nv) + 7 + 18 + 3*c->n;
}

/* One update (CentralizedSMC._update after the reference): in = [t, eta 6, nu 6, q n, qd n,
 * omega nv (thrusters), has_current, v_f 3, a_f 3, ref eta 6, q n, nu 6, qd n, nu_dot 6, qdd n];
 * driver: a Ctl of urvm_control.c built by native.pack_driver (NULL for a wrench actuator).
 * Returns 0, 1 no driver for thrusters, 2 non-finite control (u in out), 3 singular inertia (free DOFs
 * or joints), 4 RNEA failed, 5 B_red B_red^T singular (the minimum-norm solve needs full row rank),
 * 10 + the driver's code. */
int urvm_cen_update(void* handle, void* driver, const double* in, double* out) {
  Cen* c = handle;
  if (!c->wrench && !driver) return 1;
  int n = c->n, N = c->N, nv = c->nv, nu = c->nu, nc = c->nc, nf = c->nf;
  double t = in[0];
  const double *eta = in + 1, *nu_m = in + 7, *q = in + 13, *qd = q + n, *omega = qd + n;
  const double* cur = omega + (c->wrench ? 0 : nv);
  const double *rf = cur + 7, *r_eta = rf, *r_q = rf + 6, *r_nu = r_q + n, *r_qd = r_nu + 6,
               *r_nud = r_qd + n, *r_qdd = r_nud + 6;
  int has_cur = cur[0] != 0.0;
  double *o_s = out, *o_e = o_s + nc, *o_d = o_e + N, *o_u = o_d + nc, *o_tau = o_u + nu, *o_v = o_tau + n,
         *o_w = o_v + nv, *o_volt = o_w + 6;

  /* h: RNEA at zero acceleration with the current (bias_at_origin), vehicle rows at the origin; M_hat:
   * CRBA on the same transforms (assumption A33) */
  UrvmModel* m = &c->m;
  double zero3[3] = {0, 0, 0};
  urvm_model_kinematics(m, eta, nu_m, q, qd, has_cur ? cur + 1 : zero3, has_cur ? cur + 4 : zero3, 1);
  memset(c->sr, 0, (size_t)N*sizeof(double));     /* zero nu_dot (6) and qdd (n) */
  urvm_model_rnea(m, c->sr, c->sr + 6, 1, c->ro, c->ro + 6, NULL);
  double x[3];
  cross3(x, c->com0, c->ro);                 /* CoM -> origin */
  for (int k = 0; k < 3; k++) { c->h[k] = c->ro[k]; c->h[3 + k] = c->ro[3 + k] + x[k]; }
  for (int k = 0; k < n; k++) {
    double tk = c->ro[6 + k];
    if (c->passive) tk = tk + (c->damp[k]*qd[k] + c->stiff[k]*(q[k] - c->sref[k]));
    c->h[6 + k] = tk;
  }
  urvm_model_crba(m, c->H, c->tmp);
  for (int k = 0; k < n; k++) c->H[N*(6 + k) + 6 + k] += c->arm[k];

  /* e, s, r_dot over all N DOFs (sliding) */
  double R[9], Rd[9], Rr[9], qe[4], dp[3];
  euler_to_rotation(R, eta + 3);
  euler_to_rotation(Rd, r_eta + 3);
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) Rr[3*i + j] = R[i]*Rd[j] + R[3 + i]*Rd[3 + j] + R[6 + i]*Rd[6 + j];
  quat_of_rotation(qe, Rr);
  for (int k = 0; k < 3; k++) dp[k] = r_eta[k] - eta[k];
  double* e = c->e;
  for (int k = 0; k < 3; k++) { e[k] = R[k]*dp[0] + R[3 + k]*dp[1] + R[6 + k]*dp[2]; e[3 + k] = 2.0*qe[1 + k]; }
  for (int k = 0; k < n; k++) e[6 + k] = r_q[k] - q[k];
  double zd[6], zdd[6];
  mat_vec(zd, Rr, r_nu, 3, 3);
  mat_vec(zd + 3, Rr, r_nu + 3, 3, 3);
  mat_vec(zdd, Rr, r_nud, 3, 3);
  mat_vec(zdd + 3, Rr, r_nud + 3, 3, 3);
  double wxe[3];
  cross3(wxe, nu_m + 3, e);
  for (int k = 0; k < N; k++) c->sat[k] = 0.0, c->ksv[k] = 0.0, c->acc[k] = 1.0;   /* acc: Upsilon for now */
  for (int k = 0; k < nc; k++) c->acc[c->cidx[k]] = c->ups[k];
  for (int k = 0; k < N; k++) {
    double zdk = k < 6 ? zd[k] : r_qd[k - 6], zddk = k < 6 ? zdd[k] : r_qdd[k - 6];
    double zeta = k < 6 ? nu_m[k] : qd[k - 6];
    double edot = zdk - zeta;
    if (k < 3) edot -= wxe[k];
    double ups = c->acc[k];
    c->s[k] = (zdk + ups*e[k]) - zeta;
    c->rdot[k] = zddk + ups*edot;
  }
  for (int k = 0; k < nf; k++) c->s[c->fidx[k]] = 0.0;        /* free DOFs: no sliding surface */
  for (int k = 0; k < nc; k++) {
    int j = c->cidx[k];
    double z = c->s[j]/c->phi[k];
    c->sat[j] = z < -1.0 ? -1.0 : z > 1.0 ? 1.0 : z;
    c->ksv[j] = c->ks[k];
  }
  for (int k = 0; k < N; k++) c->acc[k] = c->kappa*c->s[k] + c->rdot[k];   /* K_D s + M r_dot = M (.) */

  if (demand(c, c->cidx, nc, c->fidx, nf)) return CEN_SINGULAR;
  memcpy(o_d, c->d, (size_t)nc*sizeof(double));
  /* u = B_red^T (B_red B_red^T)^-1 d: the minimum-norm solution (pinv for full row rank) */
  double* G = c->G;
  for (int i = 0; i < nc; i++)
    for (int j = 0; j <= i; j++) {
      double sgm = 0;
      for (int k = 0; k < nu; k++) sgm += c->Br[(size_t)nu*i + k]*c->Br[(size_t)nu*j + k];
      G[nc*i + j] = G[nc*j + i] = sgm;
    }
  memcpy(c->y, c->d, (size_t)nc*sizeof(double));
  if (lu_factor(G, c->piv, nc)) return CEN_RANK;
  lu_solve(G, c->piv, nc, c->y);
  matT_vec(c->u, c->Br, c->y, nc, nu);
  memcpy(o_u, c->u, (size_t)nu*sizeof(double));
  for (int k = 0; k < nc; k++) o_s[k] = c->s[c->cidx[k]];
  memcpy(o_e, e, (size_t)N*sizeof(double));
  for (int k = 0; k < nu; k++) if (!isfinite(c->u[k])) return CEN_NONFINITE;

  double* uv = o_v;
  double* tau = o_tau;
  memcpy(uv, c->u, (size_t)nv*sizeof(double));
  memcpy(tau, c->u + nv, (size_t)n*sizeof(double));
  if (c->has_tlim && !c->wrench) {
    double mx = 0;
    for (int k = 0; k < nv; k++) if (fabs(uv[k]) > mx) mx = fabs(uv[k]);
    if (mx > c->tlim) {
      /* saturated: the joints' torques again with every vehicle DOF free under the clipped thrust */
      double sc = c->tlim/mx;
      for (int k = 0; k < nv; k++) uv[k] = uv[k]*sc;
      if (demand(c, c->jidx, n, c->allidx, 6)) return CEN_SINGULAR;
      double* A = c->G;
      for (int i = 0; i < n; i++) {
        double sgm = 0;
        for (int k = 0; k < nv; k++) sgm += c->Br[(size_t)nu*i + k]*uv[k];
        tau[i] = c->d[i] - sgm;
        for (int j = 0; j < n; j++) A[n*i + j] = c->Br[(size_t)nu*i + nv + j];
      }
      if (n && lu_factor(A, c->piv, n)) return CEN_SINGULAR;
      if (n) lu_solve(A, c->piv, n, tau);
    }
  }
  if (c->has_qlim)
    for (int k = 0; k < n; k++) tau[k] = tau[k] < -c->qlim ? -c->qlim : tau[k] > c->qlim ? c->qlim : tau[k];
  if (c->wrench) {
    memcpy(o_w, uv, 6*sizeof(double));
    return CEN_OK;
  }
  mat_vec(o_w, c->lam, uv, 6, nv);
  /* shroud speeds from the velocity relative to the water (ThrusterDriver.shroud_speeds): the driver
   * takes d . (v + w x r), so it is given v - R^T v_f */
  double nrel[6];
  memcpy(nrel, nu_m, sizeof nrel);
  if (has_cur) {
    const double* vf = cur + 1;
    for (int k = 0; k < 3; k++) nrel[k] = nu_m[k] - (R[k]*vf[0] + R[3 + k]*vf[1] + R[6 + k]*vf[2]);
  }
  int rc = urvm_ctl_drive(driver, t, eta, nrel, omega, uv, 0, 1, o_volt);
  return rc ? CEN_DRIVER + rc : CEN_OK;
}

/* Latency of urvm_cen_update over count inputs (rows of urvm_cen_in_size, times increasing; the
 * driver's observer advances): ns[i] per update. Returns the first error code, or 0. */
int urvm_cen_bench(void* handle, void* driver, const double* ins, int count, double* out, double* ns) {
  Cen* c = handle;
  int stride = urvm_cen_in_size(c);
  for (int i = 0; i < count; i++) {
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    int rc = urvm_cen_update(c, driver, ins + (size_t)i*stride, out);
    clock_gettime(CLOCK_MONOTONIC, &b);
    if (rc) return rc;
    ns[i] = (double)(b.tv_sec - a.tv_sec)*1e9 + (double)(b.tv_nsec - a.tv_nsec);
  }
  return 0;
}
