/* urvm.hydro: the urvm-mj hydrodynamic layer and Healey thrusters as a MuJoCo engine plugin.
 *
 * The C twin of urvm_mj/plant/forces.py (the readable reference and the test oracle). Same
 * annotations (urvm:<body>:<field> custom numerics, see urvm_mj/plant/annotations.py), same laws:
 *
 *   passive stage (mj_passive, after M is built and factorised, before anything uses it), for
 *   every annotated body i with body-frame Jacobian J_i (6 x nv, Fossen order [lin; ang]):
 *     d->M         += J_i^T M_A,i J_i      exact added mass (thesis eq 4.5), then refactorised
 *                                          (MuJoCo's elimination, unrolled for a small dense M)
 *     qfrc_passive += J_i^T f_i            f_i = -M_A,i (Jdot_i qvel + relative acc. bias)
 *                                                + coriolis (eq 4.5) + drag (eq 4.8-4.11)
 *                                                + buoyancy and Froude-Krylov (eq 4.12-4.13)
 *     qfrc_passive += J_0^T w_ext          the external body-frame wrench at the vehicle CoM
 *   actuation stage: Healey's thruster dynamics (eq 5.17-5.26) give act_dot = [Omega_dot, u_a_dot]
 *     for every thruster actuator (dyntype user, actdim 2, site transmission) and its force = thrust,
 *     so MuJoCo's own integrator (Euler, RK4, implicit) integrates the thruster states.
 *
 * Both sums over bodies are evaluated the way MuJoCo's composite-rigid-body algorithm builds M:
 * each body's wrench and added-mass inertia are taken to world-frame spatial (com-based)
 * coordinates, summed up the tree, and projected on the dofs' cdof (see passive()). A free
 * joint's translational cdof is a world unit vector, so its products are picks.
 *
 * Per-mjData inputs live in plugin_state (so mj_copyData, mj_getState/mj_setState with
 * mjSTATE_PLUGIN and mujoco.rollout carry them): the external wrench and the current as
 *   v_f(t) = v0 + sum_k s_k(t) V_k,  a_f(t) = sum_k s_k'(t) V_k
 * with s_k a C1 smoothstep from start_k over ramp_k seconds (ramp 0: ideal step). Constant,
 * Step and Pulse currents of urvm_mj.hydro are exactly of this form.
 *
 * The configuration (parameters from the model's annotations, validated) and the scratch are per
 * mjData (plugin_data); there is no global mutable state. A second run of the passive stage on the
 * same position stage (mj_forwardSkip past mjSTAGE_POS, finite-difference derivatives) is detected
 * by comparing d->M with what this plugin last wrote, so M_A is never added twice.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define URVM_PLUGIN_NAME "urvm.hydro"

#if defined(__GNUC__) || defined(__clang__)
#define ALWAYS_INLINE static inline __attribute__((always_inline))
#else
#define ALWAYS_INLINE static inline
#endif

/* plugin_state layout */
enum {
  ST_WRENCH = 0,                   /* X Y Z K M N, body frame at the vehicle CoM */
  ST_V0 = 6,                       /* constant part of the current, world frame */
  ST_NRAMP = 9,                    /* number of ramps in use */
  ST_RAMPS = 10,                   /* per ramp: Vx Vy Vz start ramp */
  RAMP_SIZE = 5,
  MAX_RAMPS = 8,
  NSTATE = ST_RAMPS + RAMP_SIZE * MAX_RAMPS
};

enum { MAX_GAUSS = 64, DEFAULT_GAUSS = 16 };  /* default = urvm_mj.hydro.CYLINDER_GAUSS_POINTS */
enum { MAX_LEVELS = 4 };                      /* quadrature orders n, n/2, n/4, n/8 (>= 2) */
#define CLOSED_L 3.0    /* the closed form where |l*| <= CLOSED_L h and the branch points' */
#define CLOSED_W 10.0   /* distance from the axis line is <= CLOSED_W h (hydro.drag's) */
enum { DRAG_NONE = 0, DRAG_BOX = 1, DRAG_CYLINDER = 2 };
enum { H_K1, H_K2, H_KH, H_K3, H_K4, H_R, H_NGR, H_PITCH, H_AREA, H_CL, H_CD, H_N };
/* A symmetric com-based spatial inertia [[W, S], [S^T, Q]] ((ang; lin) at c, world), packed:
 * W and Q as lower triangles (00 10 11 20 21 22), S by rows, zero padding to PK (subtree sums are
 * then plain vector adds of PK numbers). */
enum { PK_W = 0, PK_Q = 6, PK_S = 12, PK = 24 };

typedef struct {
  int body;
  int diag;                 /* M_A is diagonal (the usual case): 6 products instead of 36 */
  mjtNum MA[36];
  mjtNum mf;
  mjtNum cb[3];
  int drag;
  mjtNum size[3], area[3], coef[3], rot[9];         /* box */
  mjtNum center[3], axis[3], half, radius, ccoef;    /* cylinder */
  /* where cylinder_drag takes which method (squared half-sides of rectangles around the speed
   * minimum's branch points, see there): the closed form, then each quadrature level */
  mjtNum closed_l2, closed_w2, lev_l2[MAX_LEVELS], lev_w2[MAX_LEVELS];
} UrvmBody;

typedef struct {
  int act, site, out, ctrl, adr;
  mjtNum dir[3];
  mjtNum p[H_N];
  mjtNum s2p, c2p;          /* sin, cos of twice the pitch */
} UrvmThruster;

typedef struct {
  /* configuration, immutable after init */
  mjtNum rho;
  int vehicle;
  int use_am, use_drag, use_buoy, use_thr;
  int gl_n;                                /* cylinder quadrature points, at most */
  int gl_nlev, gl_m[MAX_LEVELS];           /* the orders n >> k >= 2, cheapest first */
  mjtNum gl_x[MAX_LEVELS][MAX_GAUSS], gl_w[MAX_LEVELS][MAX_GAUSS];
  int nbody, nthr;
  UrvmBody* bodies;
  UrvmThruster* thr;
  /* scratch */
  int nv, nC;
  int nb;
  int dense;                /* M's pattern is the full lower triangle (factor_dense applies) */
  int free3;                /* dense, dofs 0-2 a free joint's translations, no other such dof */
  int nwet0, *wet0;         /* bodies with no annotation of their own: Ic starts at zero */
  mjtNum *Fc, *Ic, *acc0;   /* per body: spatial force, inertia, bias acceleration (com-based) */
  mjtNum *M_aug, *thrust;
  int have_aug;
  /* optional per-data current function (urvm_set_current_fn), evaluated once per forward
   * evaluation (passive() refreshes it, act_dot() of the same evaluation reuses it). A nonzero
   * return means the function failed (a Python exception, held by the caller): cerr is set, the
   * function is not called again and zero flow is used until urvm_step_n or
   * urvm_current_error sees the flag, so the step is abandoned instead of going on with NaN. */
  int (*cfn)(double t, double* out6);
  mjtNum ct, cv[6];
  int cvalid, cerr;
  /* the model this configuration was read from (mujoco.rollout may step one mjData with several
   * models of the same size, e.g. a set of parameter errors): its address and its numerics */
  const mjModel* model;
  mjtNum* numeric;
  int nnumeric;
  int nwalk, *mpos;         /* (dof, ancestor) pairs with an entry in d->M: its index */
  int *manc, *mstart;       /* per pair: 6 x the ancestor dof (its cdof), or -1 - k for the k-th
                             * translational dof of a free joint; first pair of each dof */
  int* dtrans;              /* k for the k-th translational dof of a free joint, else -1: its
                             * cdof is the world unit vector [0; e_k], a pick instead of a product */
} Urvm;

static void gauss_legendre(int n, mjtNum* x, mjtNum* w);

/*------------------------------------- small linear algebra ---------------------------------*/

static inline void cross3(mjtNum r[3], const mjtNum a[3], const mjtNum b[3]) {
  mjtNum x = a[1]*b[2] - a[2]*b[1], y = a[2]*b[0] - a[0]*b[2], z = a[0]*b[1] - a[1]*b[0];
  r[0] = x; r[1] = y; r[2] = z;
}

static inline void mat3T_vec(mjtNum r[3], const mjtNum R[9], const mjtNum v[3]) {  /* r = R^T v */
  for (int i = 0; i < 3; i++) r[i] = R[i]*v[0] + R[3+i]*v[1] + R[6+i]*v[2];
}

static inline void mat6_vec(mjtNum r[6], const mjtNum A[36], const mjtNum v[6]) {
  for (int i = 0; i < 6; i++) {
    mjtNum s = 0;
    for (int j = 0; j < 6; j++) s += A[6*i+j]*v[j];
    r[i] = s;
  }
}

/* r = M_A v for a body (diagonal fast path) */
static inline void ma_vec(mjtNum r[6], const mjtNum MA[36], int diag, const mjtNum v[6]) {
  if (diag) {
    for (int i = 0; i < 6; i++) r[i] = MA[7*i]*v[i];
  } else {
    mat6_vec(r, MA, v);
  }
}

/* eigenvalues of a symmetric 6x6 matrix (cyclic Jacobi), for the PSD check only */
static void eig6(const mjtNum A[36], mjtNum ev[6]) {
  mjtNum a[36];
  memcpy(a, A, sizeof(a));
  for (int sweep = 0; sweep < 100; sweep++) {
    mjtNum off = 0;
    for (int p = 0; p < 6; p++) for (int q = p+1; q < 6; q++) off += a[6*p+q]*a[6*p+q];
    if (off < 1e-300) break;
    for (int p = 0; p < 6; p++) {
      for (int q = p+1; q < 6; q++) {
        mjtNum apq = a[6*p+q];
        if (apq == 0) continue;
        mjtNum theta = (a[6*q+q] - a[6*p+p]) / (2*apq);
        mjtNum t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta*theta + 1));
        mjtNum c = 1 / sqrt(t*t + 1), s = t*c;
        for (int k = 0; k < 6; k++) {
          mjtNum akp = a[6*k+p], akq = a[6*k+q];
          a[6*k+p] = c*akp - s*akq;
          a[6*k+q] = s*akp + c*akq;
        }
        for (int k = 0; k < 6; k++) {
          mjtNum apk = a[6*p+k], aqk = a[6*q+k];
          a[6*p+k] = c*apk - s*aqk;
          a[6*q+k] = s*apk + c*aqk;
        }
      }
    }
  }
  for (int i = 0; i < 6; i++) ev[i] = a[7*i];
}

/*------------------------------------- configuration ----------------------------------------*/

/* per-body annotations: <numeric> fields and <text> fields (urvm_mj.model.mjcf_read's NUMERIC_FIELDS
 * and TEXT_FIELDS, checked by tests/native/test_field_tables.py) */
static const char* BODY_FIELDS[] = {"added_mass", "displaced_mass", "buoyancy_center", "drag_coef",
                                    "drag_area", "rot_drag_coef", "dry", NULL};
static const char* BODY_TEXT_FIELDS[] = {"drag_geom", NULL};
static const char* HEALEY_ORDER[] = {"k1", "k2", "kh", "k3", "k4", "prop_radius", "gear_ratio",
                                     "pitch", "tunnel_area", "cl_max", "cd_max"};

static int fail(char* err, int n, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(err, n, fmt, ap);
  va_end(ap);
  return -1;
}

static const mjtNum* numeric(const mjModel* m, const char* name, int* size) {
  for (int i = 0; i < m->nnumeric; i++) {
    if (!strcmp(m->names + m->name_numericadr[i], name)) {
      *size = m->numeric_size[i];
      return m->numeric_data + m->numeric_adr[i];
    }
  }
  *size = 0;
  return NULL;
}

static const char* text(const mjModel* m, const char* name) {
  for (int i = 0; i < m->ntext; i++) {
    if (!strcmp(m->names + m->name_textadr[i], name)) return m->text_data + m->text_adr[i];
  }
  return NULL;
}

static int all_finite(const mjtNum* v, int n) {
  for (int i = 0; i < n; i++) if (!isfinite(v[i])) return 0;
  return 1;
}

static int all_nonneg(const mjtNum* v, int n) {
  for (int i = 0; i < n; i++) if (!(v[i] >= 0)) return 0;
  return 1;
}

static void fmt_vec(char* buf, int n, const mjtNum* v, int k) {
  int used = snprintf(buf, n, "[");
  for (int i = 0; i < k && used < n; i++) used += snprintf(buf + used, n - used, i ? ", %.6g" : "%.6g", v[i]);
  if (used < n) snprintf(buf + used, n - used, "]");
}

static int in_table(const char* f, const char** table) {
  for (int i = 0; table[i]; i++) if (!strcmp(f, table[i])) return 1;
  return 0;
}

/* every "urvm:" annotation must be one the layer understands (catches typos); is_text: a <text>
 * element (its fields are BODY_TEXT_FIELDS), else a <numeric> (BODY_FIELDS and the globals) */
static int check_names(const mjModel* m, const char* name, int is_text, char* err, int n) {
  if (strncmp(name, "urvm:", 5)) return 0;
  const char* rest = name + 5;
  const char** fields_of_kind = is_text ? BODY_TEXT_FIELDS : BODY_FIELDS;
  if (!is_text && (!strcmp(rest, "fluid:density") || !strcmp(rest, "thruster"))) return 0;
  if (!is_text && !strncmp(rest, "thruster:", 9)) {
    if (mj_name2id(m, mjOBJ_ACTUATOR, rest + 9) >= 0) return 0;
  } else {
    const char* colon = strrchr(rest, ':');
    if (colon && colon != rest) {
      char body[256];
      int len = (int)(colon - rest);
      if (len < (int)sizeof(body)) {
        memcpy(body, rest, len);
        body[len] = 0;
        int b = mj_name2id(m, mjOBJ_BODY, body);
        if (b > 0 && in_table(colon + 1, fields_of_kind)) return 0;
        if (b > 0 && in_table(colon + 1, is_text ? BODY_FIELDS : BODY_TEXT_FIELDS)) {
          return fail(err, n, "annotation '%s' must be a <%s> element, not a <%s>", name,
                      is_text ? "numeric" : "text", is_text ? "text" : "numeric");
        }
      }
    }
  }
  char fields[256] = "";
  for (int i = 0; fields_of_kind[i]; i++) {
    size_t used = strlen(fields);
    snprintf(fields + used, sizeof(fields) - used, i ? " %s" : "%s", fields_of_kind[i]);
  }
  if (is_text) {
    return fail(err, n, "unknown <text> annotation '%s' (expected urvm:<body>:<field> with field one of %s)",
                name, fields);
  }
  return fail(err, n, "unknown annotation '%s' (expected urvm:fluid:density, urvm:thruster[:<actuator>] "
              "or urvm:<body>:<field> with field one of %s)", name, fields);
}

static int parse_added_mass(const mjtNum* v, int size, const char* where, mjtNum MA[36], char* err, int n) {
  mjtNum A[36] = {0};
  if (size == 6) {
    for (int i = 0; i < 6; i++) A[7*i] = v[i];
  } else if (size == 36) {
    memcpy(A, v, sizeof(A));
  } else {
    return fail(err, n, "%s: expected 6 (diagonal) or 36 (full 6x6) numbers, got %d", where, size);
  }
  if (!all_finite(A, 36)) return fail(err, n, "%s: non-finite entry in the added-mass matrix", where);
  mjtNum amax = 0, asym = 0;
  int ai = 0, aj = 0;
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j < 6; j++) {
      if (fabs(A[6*i+j]) > amax) amax = fabs(A[6*i+j]);
      mjtNum dsym = fabs(A[6*i+j] - A[6*j+i]);
      if (dsym > asym) { asym = dsym; ai = i; aj = j; }
    }
  }
  if (asym > 1e-9 * (amax > 1 ? amax : 1)) {
    return fail(err, n, "%s: added-mass matrix is not symmetric: M[%d,%d] = %.17g but M[%d,%d] = %.17g",
                where, ai, aj, A[6*ai+aj], aj, ai, A[6*aj+ai]);
  }
  for (int i = 0; i < 6; i++) for (int j = 0; j < 6; j++) MA[6*i+j] = 0.5 * (A[6*i+j] + A[6*j+i]);
  mjtNum ev[6];
  eig6(MA, ev);
  mjtNum lo = ev[0], hi = ev[0];
  for (int i = 1; i < 6; i++) { if (ev[i] < lo) lo = ev[i]; if (ev[i] > hi) hi = ev[i]; }
  if (lo < -1e-9 * (hi > 1 ? hi : 1)) {
    return fail(err, n, "%s: added-mass matrix is not positive semi-definite (smallest eigenvalue %.6g)",
                where, lo);
  }
  return 0;
}

static int parse_drag(const mjModel* m, int b, const char* bname, UrvmBody* B, char* err, int n) {
  char key[512], vb[512];
  int size;
  snprintf(key, sizeof(key), "urvm:%s:drag_coef", bname);
  const mjtNum* coef = numeric(m, key, &size);
  B->drag = DRAG_NONE;
  if (!coef) return 0;
  int g = -1;
  char gkey[512];
  snprintf(gkey, sizeof(gkey), "urvm:%s:drag_geom", bname);
  const char* gname = text(m, gkey);
  if (gname) {
    g = mj_name2id(m, mjOBJ_GEOM, gname);
    if (g < 0 || m->geom_bodyid[g] != b) {
      return fail(err, n, "body '%s': %s names geom '%s', which is not a geom of body '%s'",
                  bname, gkey, gname, bname);
    }
  } else {
    for (int k = m->body_geomadr[b]; k >= 0 && k < m->body_geomadr[b] + m->body_geomnum[b]; k++) {
      int t = m->geom_type[k];
      if (t == mjGEOM_BOX || t == mjGEOM_CYLINDER || t == mjGEOM_CAPSULE) { g = k; break; }
    }
    if (g < 0) {
      return fail(err, n, "body '%s' has drag_coef but no box, cylinder or capsule geom to compute drag on",
                  bname);
    }
  }
  if (!all_finite(coef, size) || !all_nonneg(coef, size)) {
    fmt_vec(vb, sizeof(vb), coef, size);
    return fail(err, n, "body '%s': %s must be finite and >= 0, got %s", bname, key, vb);
  }
  mjtNum R[9];
  mju_quat2Mat(R, m->geom_quat + 4*g);
  const mjtNum* gs = m->geom_size + 3*g;
  if (m->geom_type[g] == mjGEOM_BOX) {
    mjtNum dev = 0;
    for (int i = 0; i < 3; i++) if (fabs(m->geom_pos[3*g+i]) > dev) dev = fabs(m->geom_pos[3*g+i]);
    for (int i = 0; i < 9; i++) if (fabs(R[i] - (i % 4 == 0)) > dev) dev = fabs(R[i] - (i % 4 == 0));
    if (dev > 1e-12) {
      return fail(err, n, "box drag needs body '%s''s box geom centred on and aligned with the body frame",
                  bname);
    }
    if (size != 3) {
      return fail(err, n, "body '%s': %s for a box needs 3 numbers (C_x C_y C_z), got %d", bname, key, size);
    }
    B->drag = DRAG_BOX;
    for (int i = 0; i < 3; i++) { B->size[i] = 2 * gs[i]; B->coef[i] = coef[i]; }
    snprintf(key, sizeof(key), "urvm:%s:drag_area", bname);
    const mjtNum* area = numeric(m, key, &size);
    if (area) {
      if (size != 3 || !all_finite(area, 3) || !all_nonneg(area, 3)) {
        fmt_vec(vb, sizeof(vb), area, size);
        return fail(err, n, "body '%s': %s needs 3 finite areas >= 0, got %s", bname, key, vb);
      }
      memcpy(B->area, area, 3*sizeof(mjtNum));
    } else {
      B->area[0] = B->size[1]*B->size[2];
      B->area[1] = B->size[0]*B->size[2];
      B->area[2] = B->size[0]*B->size[1];
    }
    snprintf(key, sizeof(key), "urvm:%s:rot_drag_coef", bname);
    const mjtNum* rot = numeric(m, key, &size);
    memset(B->rot, 0, sizeof(B->rot));
    if (rot) {
      if (size != 9 || !all_finite(rot, 9) || !all_nonneg(rot, 9)) {
        fmt_vec(vb, sizeof(vb), rot, size);
        return fail(err, n, "body '%s': %s needs 9 finite numbers >= 0 (3x3), got %s", bname, key, vb);
      }
      memcpy(B->rot, rot, 9*sizeof(mjtNum));
    }
    return 0;
  }
  if (size != 1) {
    return fail(err, n, "body '%s': %s for a cylinder needs 1 number, got %d", bname, key, size);
  }
  B->drag = DRAG_CYLINDER;
  for (int i = 0; i < 3; i++) { B->center[i] = m->geom_pos[3*g+i]; B->axis[i] = R[3*i+2]; }
  B->half = gs[1];
  B->radius = gs[0];
  B->ccoef = coef[0];
  return 0;
}

static int parse_healey(const mjtNum* v, int size, const char* aname, mjtNum p[H_N], char* err, int n) {
  if (size != H_N) {
    return fail(err, n, "thruster '%s': expected %d Healey parameters (k1 k2 kh k3 k4 prop_radius "
                "gear_ratio pitch tunnel_area cl_max cd_max), got %d", aname, H_N, size);
  }
  for (int i = 0; i < H_N; i++) {
    if (!isfinite(v[i])) return fail(err, n, "thruster '%s': %s = %g is not finite", aname, HEALEY_ORDER[i], v[i]);
    p[i] = v[i];
  }
  static const int positive[] = {H_K2, H_KH, H_K3, H_R, H_NGR, H_AREA};
  static const int nonneg[] = {H_K1, H_K4, H_CL, H_CD};
  for (int i = 0; i < 6; i++) {
    if (!(p[positive[i]] > 0)) {
      return fail(err, n, "thruster '%s': %s = %g must be > 0", aname, HEALEY_ORDER[positive[i]], p[positive[i]]);
    }
  }
  for (int i = 0; i < 4; i++) {
    if (!(p[nonneg[i]] >= 0)) {
      return fail(err, n, "thruster '%s': %s = %g must be >= 0", aname, HEALEY_ORDER[nonneg[i]], p[nonneg[i]]);
    }
  }
  return 0;
}

static int flag(const mjModel* m, int instance, const char* key) {
  const char* s = instance >= 0 ? mj_getPluginConfig(m, instance, key) : NULL;
  if (!s || !*s) return 1;
  return !(!strcmp(s, "false") || !strcmp(s, "0") || !strcmp(s, "off"));
}

static void urvm_free(Urvm* u) {
  if (!u) return;
  free(u->bodies); free(u->thr);
  free(u->Fc); free(u->Ic); free(u->acc0);
  free(u->M_aug); free(u->thrust); free(u->numeric); free(u->mpos);
  free(u->manc); free(u->mstart); free(u->dtrans); free(u->wet0);
  free(u);
}

/* Read and validate the annotations of a compiled model (annotations.py's rules). */
static int urvm_parse(const mjModel* m, int instance, Urvm* u, char* err, int n) {
  char key[512], where[600], vb[512];
  int size;
  for (int i = 0; i < m->nnumeric; i++) if (check_names(m, m->names + m->name_numericadr[i], 0, err, n)) return -1;
  for (int i = 0; i < m->ntext; i++) if (check_names(m, m->names + m->name_textadr[i], 1, err, n)) return -1;

  const mjtNum* rho = numeric(m, "urvm:fluid:density", &size);
  u->rho = 998.0;
  if (rho) {
    if (size != 1 || !isfinite(rho[0]) || rho[0] < 0) {
      fmt_vec(vb, sizeof(vb), rho, size);
      return fail(err, n, "urvm:fluid:density must be one finite number >= 0, got %s", vb);
    }
    u->rho = rho[0];
  }
  u->use_am = flag(m, instance, "added_mass");
  u->use_drag = flag(m, instance, "drag");
  u->use_buoy = flag(m, instance, "buoyancy");
  u->use_thr = flag(m, instance, "thrusters");
  const char* gp = instance >= 0 ? mj_getPluginConfig(m, instance, "gauss_points") : NULL;
  u->gl_n = DEFAULT_GAUSS;
  if (gp && *gp) {
    char* end;
    long g = strtol(gp, &end, 10);
    if (*end || g < 1 || g > MAX_GAUSS) {
      return fail(err, n, "plugin config gauss_points = '%s' must be an integer in [1, %d]", gp, MAX_GAUSS);
    }
    u->gl_n = (int) g;
  }
  u->gl_nlev = 0;
  for (int g = u->gl_n; u->gl_nlev < MAX_LEVELS && (g >= 2 || !u->gl_nlev); g /= 2) u->gl_nlev++;
  for (int k = 0, g = u->gl_n; k < u->gl_nlev; k++, g /= 2) {
    int lev = u->gl_nlev - 1 - k;
    u->gl_m[lev] = g;
    gauss_legendre(g, u->gl_x[lev], u->gl_w[lev]);
  }

  u->bodies = (UrvmBody*) calloc(m->nbody > 1 ? m->nbody : 1, sizeof(UrvmBody));
  u->nbody = 0;
  for (int b = 1; b < m->nbody; b++) {
    const char* name = m->names + m->name_bodyadr[b];
    if (!*name) return fail(err, n, "body #%d has no name; hydrodynamic annotations are keyed by body name", b);
    snprintf(key, sizeof(key), "urvm:%s:dry", name);
    const mjtNum* dry = numeric(m, key, &size);
    if (dry && size >= 1 && dry[0] == 1) continue;
    snprintf(key, sizeof(key), "urvm:%s:added_mass", name);
    const mjtNum* am = numeric(m, key, &size);
    int am_size = size;
    char key2[512];
    snprintf(key2, sizeof(key2), "urvm:%s:displaced_mass", name);
    const mjtNum* mf = numeric(m, key2, &size);
    int mf_size = size;
    if (!am || !mf) {
      return fail(err, n, "body '%s': missing hydrodynamic annotation(s) %s%s%s (or mark it dry with "
                  "<numeric name=\"urvm:%s:dry\" data=\"1\"/>)", name, am ? "" : key,
                  (!am && !mf) ? ", " : "", mf ? "" : key2, name);
    }
    UrvmBody* B = u->bodies + u->nbody;
    B->body = b;
    snprintf(where, sizeof(where), "body '%s', field %s", name, key);
    if (parse_added_mass(am, am_size, where, B->MA, err, n)) return -1;
    B->diag = 1;
    for (int i = 0; i < 36; i++) if (i % 7 && B->MA[i] != 0) B->diag = 0;
    if (mf_size != 1 || !isfinite(mf[0]) || mf[0] < 0) {
      fmt_vec(vb, sizeof(vb), mf, mf_size);
      return fail(err, n, "body '%s': %s must be one finite number >= 0 kg, got %s", name, key2, vb);
    }
    B->mf = mf[0];
    snprintf(key, sizeof(key), "urvm:%s:buoyancy_center", name);
    const mjtNum* cb = numeric(m, key, &size);
    if (cb) {
      if (size != 3 || !all_finite(cb, 3)) {
        fmt_vec(vb, sizeof(vb), cb, size);
        return fail(err, n, "body '%s': %s must be 3 finite numbers, got %s", name, key, vb);
      }
      memcpy(B->cb, cb, 3*sizeof(mjtNum));
    } else {
      memcpy(B->cb, m->body_ipos + 3*b, 3*sizeof(mjtNum));
    }
    if (parse_drag(m, b, name, B, err, n)) return -1;
    if (B->drag == DRAG_CYLINDER) {
      /* the closed form's rectangle; m-point Gauss-Legendre (m >= 2) where the branch points are
       * outside the rectangle [-a h, a h] x [-b h, b h] that holds the Bernstein ellipse of
       * rho_m = 10^(9/(m-1)): its error is then ~ rho_m^-(2m-2) < 1e-18 (m = 1: only as the last level) */
      mjtNum h = B->half, cl = CLOSED_L*h, cw = CLOSED_W*h;
      B->closed_l2 = cl*cl;
      B->closed_w2 = cw*cw;
      for (int k = 0; k < u->gl_nlev; k++) {
        int g = u->gl_m[k];
        mjtNum r0 = g >= 2 ? pow(10.0, 9.0/(g - 1)) : INFINITY;
        mjtNum ah = 0.5*(r0 + 1/r0)*h, bh = 0.5*(r0 - 1/r0)*h;
        B->lev_l2[k] = g >= 2 ? ah*ah : INFINITY;
        B->lev_w2[k] = g >= 2 ? bh*bh : INFINITY;
      }
    }
    u->nbody++;
  }

  int dsize;
  const mjtNum* dflt = numeric(m, "urvm:thruster", &dsize);
  u->thr = (UrvmThruster*) calloc(m->nactuator > 0 ? m->nactuator : 1, sizeof(UrvmThruster));
  u->nthr = 0;
  for (int a = 0; a < m->nactuator; a++) {
    if (!(m->actuator_dyntype[a] == mjDYN_USER && m->actuator_actnum[a] == 2 &&
          m->actuator_trntype[a] == mjTRN_SITE)) continue;
    const char* aname = m->names + m->name_actuatoradr[a];
    snprintf(key, sizeof(key), "urvm:thruster:%s", aname);
    const mjtNum* v = numeric(m, key, &size);
    if (!v) { v = dflt; size = dsize; }
    if (!v) {
      return fail(err, n, "thruster actuator '%s' has no Healey parameters (urvm:thruster or %s)", aname, key);
    }
    UrvmThruster* T = u->thr + u->nthr;
    if (parse_healey(v, size, aname, T->p, err, n)) return -1;
    T->s2p = sin(2*T->p[H_PITCH]);
    T->c2p = cos(2*T->p[H_PITCH]);
    T->act = a;
    T->out = m->actuator_outadr[a];
    T->ctrl = m->actuator_ctrladr[a];
    T->site = m->actuator_trnid[2*a];
    T->adr = m->actuator_actadr[a];
    const mjtNum* gear = m->actuator_gear + 6*T->out;
    mjtNum gn = sqrt(gear[0]*gear[0] + gear[1]*gear[1] + gear[2]*gear[2]);
    if (gear[3] != 0 || gear[4] != 0 || gear[5] != 0 || gn == 0) {
      fmt_vec(vb, sizeof(vb), gear, 6);
      return fail(err, n, "thruster '%s' gear must be a pure force direction [gx gy gz 0 0 0], got %s", aname, vb);
    }
    for (int i = 0; i < 3; i++) T->dir[i] = gear[i] / gn;
    u->nthr++;
  }

  u->vehicle = -1;
  for (int j = 0; j < m->njnt && u->vehicle < 0; j++) {
    if (m->jnt_type[j] == mjJNT_FREE) u->vehicle = m->jnt_bodyid[j];
  }
  for (int b = 1; b < m->nbody && u->vehicle < 0; b++) {
    if (m->body_parentid[b] == 0) u->vehicle = b;
  }
  if (u->vehicle < 0) return fail(err, n, "no body below the world; nothing to simulate");

  /* where J^T M_A J goes: for dof j and each of its ancestors i (walking dof_parentid from j),
   * the index of entry (j, i) in MuJoCo's sparse M; pairs where MuJoCo's reduced pattern has no
   * entry (a lone simple free body: its translational dofs are decoupled in M) are left out. Those couplings
   * are dropped, as layer.py does; they vanish while the body's axes are aligned with the world. */
  u->nwalk = 0;
  for (int j = 0; j < m->nv; j++) for (int i = j; i >= 0; i = m->dof_parentid[i]) u->nwalk++;
  u->mpos = (int*) malloc((u->nwalk + 1)*sizeof(int));
  u->manc = (int*) malloc((u->nwalk + 1)*sizeof(int));
  u->mstart = (int*) malloc((m->nv + 1)*sizeof(int));
  u->dtrans = (int*) malloc((m->nv + 1)*sizeof(int));
  if (!u->mpos || !u->manc || !u->mstart || !u->dtrans) return fail(err, n, "out of memory");
  for (int j = 0; j < m->nv; j++) {
    int jn = m->dof_jntid[j];
    u->dtrans[j] = m->jnt_type[jn] == mjJNT_FREE && j - m->jnt_dofadr[jn] < 3 ? j - m->jnt_dofadr[jn] : -1;
  }
  for (int j = 0, q = 0; j < m->nv; j++) {
    u->mstart[j] = q;
    for (int i = j; i >= 0; i = m->dof_parentid[i]) {
      int pos = -1;
      for (int e = m->M_rowadr[j]; e < m->M_rowadr[j] + m->M_rownnz[j]; e++) {
        if (m->M_colind[e] == i) pos = e;
      }
      if (pos < 0) continue;
      u->mpos[q] = pos;
      u->manc[q++] = u->dtrans[i] >= 0 ? -1 - u->dtrans[i] : 6*i;
    }
    u->mstart[j+1] = q;
  }

  u->dense = m->nC == m->nv*(m->nv + 1)/2;
  for (int j = 0; j < m->nv && u->dense; j++) {
    u->dense = m->M_rowadr[j] == j*(j + 1)/2 && m->M_rownnz[j] == j + 1;
    for (int i = 0; i <= j && u->dense; i++) u->dense = m->M_colind[m->M_rowadr[j] + i] == i;
  }
  u->free3 = u->dense && m->nv >= 3 && u->dtrans[0] == 0 && u->dtrans[1] == 1 && u->dtrans[2] == 2;
  for (int j = 3; j < m->nv && u->free3; j++) u->free3 = u->dtrans[j] < 0;
  u->model = m;
  u->nnumeric = m->nnumericdata;
  u->numeric = (mjtNum*) malloc((m->nnumericdata + 1)*sizeof(mjtNum));
  if (!u->numeric) return fail(err, n, "out of memory");
  memcpy(u->numeric, m->numeric_data, m->nnumericdata*sizeof(mjtNum));

  int nC = u->nC = m->nC;
  u->nv = m->nv;
  u->nb = m->nbody;
  u->Fc = (mjtNum*) calloc(6*m->nbody, sizeof(mjtNum));
  u->Ic = (mjtNum*) calloc(PK*m->nbody, sizeof(mjtNum));
  u->acc0 = (mjtNum*) calloc(6*m->nbody, sizeof(mjtNum));
  u->M_aug = (mjtNum*) calloc(nC + 1, sizeof(mjtNum));
  u->thrust = (mjtNum*) calloc(u->nthr + 1, sizeof(mjtNum));
  if (!u->Fc || !u->Ic || !u->acc0 || !u->M_aug || !u->thrust) return fail(err, n, "out of memory");
  u->wet0 = (int*) malloc((m->nbody + 1)*sizeof(int));
  if (!u->wet0) return fail(err, n, "out of memory");
  u->nwet0 = 0;
  for (int b = 0; b < m->nbody; b++) {
    int own = 0;
    for (int k = 0; k < u->nbody; k++) own |= u->bodies[k].body == b;
    if (!own) u->wet0[u->nwet0++] = b;
  }
  u->have_aug = 0;
  return 0;
}

/*------------------------------------- inputs -----------------------------------------------*/

/* world-frame current (v_f, a_f) at time t from the plugin state (urvm_mj.hydro.current) */
static void current_ramps(const mjtNum* st, mjtNum t, mjtNum v[3], mjtNum a[3]) {
  v[0] = st[ST_V0]; v[1] = st[ST_V0+1]; v[2] = st[ST_V0+2];
  a[0] = a[1] = a[2] = 0;
  int nr = (int) st[ST_NRAMP];
  if (nr > MAX_RAMPS) nr = MAX_RAMPS;
  for (int k = 0; k < nr; k++) {
    const mjtNum* r = st + ST_RAMPS + RAMP_SIZE*k;
    mjtNum s, ds;
    if (r[4] == 0) {
      s = t >= r[3] ? 1.0 : 0.0;
      ds = 0.0;
    } else {
      mjtNum x = (t - r[3]) / r[4];
      x = x < 0 ? 0 : (x > 1 ? 1 : x);
      s = x*x*(3.0 - 2.0*x);
      ds = 6.0*x*(1.0 - x) / r[4];
    }
    for (int i = 0; i < 3; i++) { v[i] += s*r[i]; a[i] += ds*r[i]; }
  }
}

/* the current: a function set on this data (evaluated once per time), else the plugin state */
static void current(Urvm* u, const mjtNum* st, mjtNum t, mjtNum v[3], mjtNum a[3]) {
  if (!u->cfn) {
    current_ramps(st, t, v, a);
    return;
  }
  if (!u->cvalid || u->ct != t) {
    if (u->cerr || u->cfn(t, u->cv)) {
      u->cerr = 1;
      memset(u->cv, 0, sizeof(u->cv));
    }
    u->ct = t;
    u->cvalid = 1;
  }
  for (int i = 0; i < 3; i++) { v[i] = u->cv[i]; a[i] = u->cv[3+i]; }
}

/*------------------------------------- force laws (urvm_mj.hydro) ---------------------------*/

/* -C_A(nu_r) nu_r (eq 4.5): -[w x p_l; v x p_l + w x p_a], p = M_A nu_r */
static void coriolis(mjtNum f[6], const mjtNum MA[36], int diag, const mjtNum nur[6]) {
  mjtNum p[6], c1[3], c2[3], c3[3];
  ma_vec(p, MA, diag, nur);
  cross3(c1, nur+3, p);
  cross3(c2, nur, p);
  cross3(c3, nur+3, p+3);
  for (int i = 0; i < 3; i++) { f[i] = -c1[i]; f[3+i] = -(c2[i] + c3[i]); }
}

/* box strip drag (eq 4.8-4.10), body frame at the box centre */
static void box_drag(mjtNum f[6], const mjtNum nur[6], const UrvmBody* B, mjtNum rho) {
  mjtNum speed = sqrt(nur[0]*nur[0] + nur[1]*nur[1] + nur[2]*nur[2]);
  for (int i = 0; i < 3; i++) f[i] = -0.5*rho*B->area[i]*B->coef[i]*nur[i]*speed;
  const mjtNum* D = B->size;
  for (int j = 0; j < 3; j++) {
    mjtNum w = nur[3+j], mom = 0;
    for (int k = 0; k < 3; k++) {
      if (k == j) continue;
      int l = 3 - j - k;
      mjtNum D4 = D[l]*D[l]*D[l]*D[l];
      mom -= 0.5*rho*B->rot[3*j+k]*D[j]*D4/32.0*w*fabs(w);
    }
    f[3+j] = mom;
  }
}

/* n-point Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_n, as numpy's leggauss) */
static void gauss_legendre(int n, mjtNum* x, mjtNum* w) {
  for (int i = 0; i < (n + 1)/2; i++) {
    mjtNum z = cos(mjPI*(i + 0.75)/(n + 0.5)), p1 = 1, p2 = 0, dp = 1;
    for (int it = 0; it < 100; it++) {
      p1 = 1; p2 = 0;
      for (int j = 1; j <= n; j++) { mjtNum p3 = p2; p2 = p1; p1 = ((2*j - 1)*z*p2 - (j - 1)*p3)/j; }
      dp = n*(z*p1 - p2)/(z*z - 1);
      mjtNum dz = p1/dp;
      z -= dz;
      if (fabs(dz) < 1e-17) break;
    }
    p1 = 1; p2 = 0;
    for (int j = 1; j <= n; j++) { mjtNum p3 = p2; p2 = p1; p1 = ((2*j - 1)*z*p2 - (j - 1)*p3)/j; }
    dp = n*(z*p1 - p2)/(z*z - 1);
    x[i] = -z; x[n - 1 - i] = z;
    w[i] = w[n - 1 - i] = 2/((1 - z*z)*dp*dp);
  }
  if (n % 2) x[n/2] = 0;
}

/* x[0] + ... + x[15] by pairwise halving (fixed-size elementwise steps: vectorised; a fixed order) */
static inline mjtNum sum16(const mjtNum* restrict x) {
  mjtNum a[8];
  for (int i = 0; i < 8; i++) a[i] = x[i] + x[i+8];
  for (int i = 0; i < 4; i++) a[i] += a[i+4];
  return (a[0] + a[2]) + (a[1] + a[3]);
}

/* S_p = int_{-h}^{h} l^p |v_n(l)| dl (p = 0, 1, 2) by n-point Gauss-Legendre on the whole length,
 * with |v_n(l)|^2 = bb (l - lmin)^2 + d2 (a sum of non-negative terms), where cylinder_drag found
 * the integrand smooth enough for n points. An elementwise loop, then pairwise sums of blocks of 16
 * (zero-padded): vectorised, and the same result on every run. */
static inline void cyl_quadrature(mjtNum S[3], mjtNum h, mjtNum bb, mjtNum lmin, mjtNum d2,
                                  int n, const mjtNum* restrict x, const mjtNum* restrict w) {
  mjtNum P0[MAX_GAUSS], P1[MAX_GAUSS], P2[MAX_GAUSS];
  if (n > MAX_GAUSS) n = MAX_GAUSS;        /* parse() guarantees it; tells the compiler */
  for (int q = 0; q < n; q++) {
    mjtNum l = h*x[q], t = l - lmin;
    mjtNum dn = sqrt(bb*(t*t) + d2)*w[q], ldn = l*dn;
    P0[q] = dn; P1[q] = ldn; P2[q] = l*ldn;
  }
  int nb = (n + 15)/16;
  for (int q = n; q < 16*nb; q++) P0[q] = P1[q] = P2[q] = 0;
  mjtNum s0 = 0, s1 = 0, s2 = 0;
  for (int k = 0; k < nb; k++) {
    s0 += sum16(P0 + 16*k); s1 += sum16(P1 + 16*k); s2 += sum16(P2 + 16*k);
  }
  S[0] = h*s0;
  S[1] = h*s1;
  S[2] = h*s2;
}

/* T_q = int_{t1}^{t2} t^q s(t) dt (q = 0, 1, 2) in closed form, s = sqrt(bb t^2 + d2), bb > 0:
 *   T_0 = [t s]/2 + d2/(2 sqrt(bb)) log(P(t2)/P(t1)),  P(t) = sqrt(bb) t + s (= d2/(s - sqrt(bb) t)
 *         for t < 0: no difference), i.e. the asinh terms of both ends in one logarithm;
 *   T_1 = [(s^3 - d2^(3/2))/(3 bb)], each end as t^2 (s^2 + s sD + d2)/(3 (s + sD)) (no 1/bb);
 *   T_2 = ([t s^3] - d2 T_0)/(4 bb), from d/dt (t s^3) = 4 bb t^2 s + d2 s; the difference loses at
 *         most a factor ~ (sD/(sqrt(bb) h))^2 / 4 <= CLOSED_W^2 / 4 of accuracy where it is used.
 * [g] = g(t2) - g(t1). As urvm_mj.hydro.drag. */
static inline void strip_closed(mjtNum Tq[3], mjtNum t1, mjtNum t2, mjtNum bb, mjtNum d2) {
  mjtNum sB = sqrt(bb), sD = sqrt(d2);
  mjtNum q1 = bb*(t1*t1) + d2, q2 = bb*(t2*t2) + d2, s1 = sqrt(q1), s2 = sqrt(q2);
  mjtNum t0 = 0.5*(t2*s2 - t1*s1);
  if (d2 > 0) {
    mjtNum p1 = t1 >= 0 ? sB*t1 + s1 : d2/(s1 - sB*t1), p2 = t2 >= 0 ? sB*t2 + s2 : d2/(s2 - sB*t2);
    t0 += 0.5*d2/sB*log(p2/p1);
  }
  mjtNum e1 = s1 + sD, e2 = s2 + sD;
  mjtNum g1 = e1 > 0 ? t1*t1*(q1 + s1*sD + d2)/(3.0*e1) : 0;
  mjtNum g2 = e2 > 0 ? t2*t2*(q2 + s2*sD + d2)/(3.0*e2) : 0;
  Tq[0] = t0;
  Tq[1] = g2 - g1;
  Tq[2] = ((t2*(q2/bb)*s2 - t1*(q1/bb)*s1) - (d2/bb)*t0)/4.0;   /* q/bb: no overflow of q s */
}

/* cylinder normal-flow strip drag (eq 4.11), about the body origin, as urvm_mj.hydro.cylinder_drag:
 * v_n(l) = alpha + l beta, |v_n|^2 = bb (l - l*)^2 + d2, whose branch points l* +- i sqrt(d2/bb)
 * choose the method: within CLOSED_L h of the middle along the axis and CLOSED_W h off it, the exact
 * integrals (strip_closed, about l*); else Gauss-Legendre on the whole length with the fewest of
 * n, n/2, n/4, n/8 points whose error bound holds there (B->lev_*), n if none. With
 * S_p = int l^p |v_n| dl: int |v_n| v_n = alpha S0 + beta S1, int l |v_n| v_n = alpha S1 + beta S2. */
static void cylinder_drag(mjtNum f[6], const mjtNum nur[6], const UrvmBody* B, const Urvm* u) {
  const mjtNum *v = nur, *w = nur + 3, *e = B->axis, *c = B->center;
  mjtNum wc[3], a[3], b[3], alpha[3], beta[3], perp[3];
  cross3(wc, w, c);
  for (int i = 0; i < 3; i++) a[i] = v[i] + wc[i];
  cross3(b, w, e);
  mjtNum ae = a[0]*e[0] + a[1]*e[1] + a[2]*e[2], be = b[0]*e[0] + b[1]*e[1] + b[2]*e[2];
  for (int i = 0; i < 3; i++) { alpha[i] = a[i] - ae*e[i]; beta[i] = b[i] - be*e[i]; }
  mjtNum bb = beta[0]*beta[0] + beta[1]*beta[1] + beta[2]*beta[2];
  mjtNum h = B->half, lmin = bb > 0 ? -(alpha[0]*beta[0] + alpha[1]*beta[1] + alpha[2]*beta[2]) / bb : 0;
  for (int i = 0; i < 3; i++) perp[i] = alpha[i] + lmin*beta[i];
  mjtNum d2 = perp[0]*perp[0] + perp[1]*perp[1] + perp[2]*perp[2], l2 = lmin*lmin;
  mjtNum S[3];
  if (bb > 0 && l2 <= B->closed_l2 && d2 <= bb*B->closed_w2) {
    mjtNum T[3];
    strip_closed(T, -h - lmin, h - lmin, bb, d2);
    S[0] = T[0];
    S[1] = T[1] + lmin*T[0];
    S[2] = T[2] + lmin*(2.0*T[1] + lmin*T[0]);
  } else {
    int k = 0;
    while (k < u->gl_nlev - 1 && l2 <= B->lev_l2[k] && d2 <= bb*B->lev_w2[k]) k++;
    int m = u->gl_m[k];
    const mjtNum *x = u->gl_x[k], *wq = u->gl_w[k];
    switch (m) {                           /* constant trip counts let the compiler unroll */
      case 2: cyl_quadrature(S, h, bb, lmin, d2, 2, x, wq); break;
      case 4: cyl_quadrature(S, h, bb, lmin, d2, 4, x, wq); break;
      case 8: cyl_quadrature(S, h, bb, lmin, d2, 8, x, wq); break;
      case 16: cyl_quadrature(S, h, bb, lmin, d2, 16, x, wq); break;
      default: cyl_quadrature(S, h, bb, lmin, d2, m, x, wq);
    }
  }
  mjtNum k = -0.5*u->rho*B->ccoef*2.0*B->radius, force[3], first[3], mo1[3], mo2[3];
  for (int i = 0; i < 3; i++) {
    force[i] = k*(alpha[i]*S[0] + beta[i]*S[1]);
    first[i] = k*(alpha[i]*S[1] + beta[i]*S[2]);
  }
  cross3(mo1, c, force);
  cross3(mo2, e, first);
  for (int i = 0; i < 3; i++) { f[i] = force[i]; f[3+i] = mo1[i] + mo2[i]; }
}

/* a body-frame wrench f = [force; moment at the origin] as a world spatial force [torque; force]
 * at c (r = origin - c), added to Fc */
static inline void add_wrench(mjtNum Fc[6], const mjtNum R[9], const mjtNum r[3], const mjtNum f[6]) {
  mjtNum F[3], T[3], rF[3];
  for (int i = 0; i < 3; i++) {
    F[i] = R[3*i]*f[0] + R[3*i+1]*f[1] + R[3*i+2]*f[2];
    T[i] = R[3*i]*f[3] + R[3*i+1]*f[4] + R[3*i+2]*f[5];
  }
  cross3(rF, r, F);
  for (int i = 0; i < 3; i++) { Fc[i] += T[i] + rF[i]; Fc[3+i] += F[i]; }
}

/* index of entry (i, j) of a packed symmetric 3x3 */
ALWAYS_INLINE int sym3(int i, int j) { return i >= j ? i*(i + 1)/2 + j : j*(j + 1)/2 + i; }

/* P = X^T M_A X packed: the body's added mass as a com-based spatial inertia, X the map from
 * com-based spatial velocity to the body-frame nu: nu_lin = R^T (v - r x w), nu_ang = R^T w */
static void set_inertia(mjtNum P[PK], const mjtNum R[9], const mjtNum r[3], const mjtNum MA[36], int diag) {
  mjtNum* restrict W = P + PK_W;
  mjtNum* restrict Q = P + PK_Q;
  mjtNum* restrict S = P + PK_S;
  P[21] = P[22] = P[23] = 0;
  if (diag) {
    /* M_A = diag(Dl, Da): Q = R Dl R^T, W = R Da R^T + S [r]x^T, S = [r]x Q (row i of S [r]x^T
     * is r x row i of S); written out, lower triangles only */
    const mjtNum l0 = MA[0], l1 = MA[7], l2 = MA[14], a0 = MA[21], a1 = MA[28], a2 = MA[35];
    const mjtNum R0 = R[0], R1 = R[1], R2 = R[2], R3 = R[3], R4 = R[4], R5 = R[5];
    const mjtNum R6 = R[6], R7 = R[7], R8 = R[8];
    const mjtNum x0 = l0*R0, x1 = l1*R1, x2 = l2*R2, x3 = l0*R3, x4 = l1*R4, x5 = l2*R5;
    const mjtNum x6 = l0*R6, x7 = l1*R7, x8 = l2*R8;
    const mjtNum y0 = a0*R0, y1 = a1*R1, y2 = a2*R2, y3 = a0*R3, y4 = a1*R4, y5 = a2*R5;
    const mjtNum y6 = a0*R6, y7 = a1*R7, y8 = a2*R8;
    const mjtNum q00 = x0*R0 + x1*R1 + x2*R2, q10 = x3*R0 + x4*R1 + x5*R2, q11 = x3*R3 + x4*R4 + x5*R5;
    const mjtNum q20 = x6*R0 + x7*R1 + x8*R2, q21 = x6*R3 + x7*R4 + x8*R5, q22 = x6*R6 + x7*R7 + x8*R8;
    const mjtNum r0 = r[0], r1 = r[1], r2 = r[2];
    /* S = [r]x Q, Q symmetric: column j of Q is (q0j, q1j, q2j) */
    const mjtNum s00 = r1*q20 - r2*q10, s01 = r1*q21 - r2*q11, s02 = r1*q22 - r2*q21;
    const mjtNum s10 = r2*q00 - r0*q20, s11 = r2*q10 - r0*q21, s12 = r2*q20 - r0*q22;
    const mjtNum s20 = r0*q10 - r1*q00, s21 = r0*q11 - r1*q10, s22 = r0*q21 - r1*q20;
    Q[0] = q00; Q[1] = q10; Q[2] = q11; Q[3] = q20; Q[4] = q21; Q[5] = q22;
    S[0] = s00; S[1] = s01; S[2] = s02;
    S[3] = s10; S[4] = s11; S[5] = s12;
    S[6] = s20; S[7] = s21; S[8] = s22;
    /* (S [r]x^T)_ij = (r x S_i)_j */
    W[0] = y0*R0 + y1*R1 + y2*R2 + (r1*s02 - r2*s01);
    W[1] = y3*R0 + y4*R1 + y5*R2 + (r1*s12 - r2*s11);
    W[2] = y3*R3 + y4*R4 + y5*R5 + (r2*s10 - r0*s12);
    W[3] = y6*R0 + y7*R1 + y8*R2 + (r1*s22 - r2*s21);
    W[4] = y6*R3 + y7*R4 + y8*R5 + (r2*s20 - r0*s22);
    W[5] = y6*R6 + y7*R7 + y8*R8 + (r0*s21 - r1*s20);
    return;
  }
  mjtNum X[36] = {0}, Y[36], I[36];
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) {
      mjtNum Rt = R[3*j+i];                         /* (R^T)_ij */
      X[6*i + 3 + j] = Rt;                          /* nu_lin <- v */
      X[6*(3+i) + j] = Rt;                          /* nu_ang <- w */
    }
    /* nu_lin <- w: row i of -R^T [r]x, with a = row i of R^T: -a^T [r]x = (r x a)^T */
    const mjtNum a[3] = {R[i], R[3+i], R[6+i]};
    mjtNum row[3];
    cross3(row, r, a);
    for (int j = 0; j < 3; j++) X[6*i + j] = row[j];
  }
  for (int i = 0; i < 6; i++) for (int j = 0; j < 6; j++) {
    mjtNum s = 0;
    for (int k = 0; k < 6; k++) s += MA[6*i + k]*X[6*k + j];
    Y[6*i + j] = s;
  }
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j <= i; j++) {
      mjtNum s = 0;
      for (int k = 0; k < 6; k++) s += X[6*k + i]*Y[6*k + j];
      I[6*i + j] = I[6*j + i] = s;
    }
  }
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j <= i; j++) {
      W[sym3(i, j)] = I[6*i + j];
      Q[sym3(i, j)] = I[6*(3+i) + 3 + j];
    }
    for (int j = 0; j < 3; j++) S[3*i+j] = I[6*i + 3 + j];
  }
}

/* F = P v for a packed spatial inertia P */
ALWAYS_INLINE void packed_vec(mjtNum F[6], const mjtNum* restrict P, const mjtNum* restrict v) {
  const mjtNum *W = P + PK_W, *Q = P + PK_Q, *S = P + PK_S;
  F[0] = W[0]*v[0] + W[1]*v[1] + W[3]*v[2] + S[0]*v[3] + S[1]*v[4] + S[2]*v[5];
  F[1] = W[1]*v[0] + W[2]*v[1] + W[4]*v[2] + S[3]*v[3] + S[4]*v[4] + S[5]*v[5];
  F[2] = W[3]*v[0] + W[4]*v[1] + W[5]*v[2] + S[6]*v[3] + S[7]*v[4] + S[8]*v[5];
  F[3] = S[0]*v[0] + S[3]*v[1] + S[6]*v[2] + Q[0]*v[3] + Q[1]*v[4] + Q[3]*v[5];
  F[4] = S[1]*v[0] + S[4]*v[1] + S[7]*v[2] + Q[1]*v[3] + Q[2]*v[4] + Q[4]*v[5];
  F[5] = S[2]*v[0] + S[5]*v[1] + S[8]*v[2] + Q[3]*v[3] + Q[4]*v[4] + Q[5]*v[5];
}

/* F = P [0; e_k]: column 3 + k of a packed spatial inertia */
ALWAYS_INLINE void packed_col(mjtNum F[6], const mjtNum* restrict P, int k) {
  static const int col[3][3] = {{0, 1, 3}, {1, 2, 4}, {3, 4, 5}};   /* sym3(i, k) */
  const mjtNum *Q = P + PK_Q, *S = P + PK_S;
  F[0] = S[k]; F[1] = S[3 + k]; F[2] = S[6 + k];
  F[3] = Q[col[k][0]]; F[4] = Q[col[k][1]]; F[5] = Q[col[k][2]];
}

/* This data's configuration for model m, re-read when the data is stepped with another model. */
static Urvm* config(const mjModel* m, mjData* d, int instance) {
  Urvm* u = (Urvm*) d->plugin_data[instance];
  if (!u) return NULL;
  if (u->model == m && u->nnumeric == m->nnumericdata &&
      !memcmp(u->numeric, m->numeric_data, m->nnumericdata*sizeof(mjtNum))) {
    return u;
  }
  char err[1024];
  Urvm* fresh = (Urvm*) calloc(1, sizeof(Urvm));
  if (!fresh || urvm_parse(m, instance, fresh, err, sizeof(err))) {
    urvm_free(fresh);
    mju_error(URVM_PLUGIN_NAME ": %s", fresh ? err : "out of memory");
    return NULL;
  }
  fresh->cfn = u->cfn;
  fresh->cerr = u->cerr;
  urvm_free(u);
  d->plugin_data[instance] = (uintptr_t) fresh;
  return fresh;
}

/*------------------------------------- plugin callbacks -------------------------------------*/

/* MuJoCo's reverse L^T D L elimination (mj_factorI) of a dense lower triangle stored by rows, in
 * place; 0, or -1 at a pivot below mjMINVAL. Inlined with a constant nv, the compiler unrolls it. */
ALWAYS_INLINE int ldl_dense(mjtNum* restrict L, mjtNum* restrict dinv, int nv) {
#pragma GCC unroll 16
  for (int k = nv - 1; k >= 0; k--) {
    mjtNum* Lk = L + k*(k + 1)/2;
    if (!(Lk[k] >= mjMINVAL)) return -1;
    mjtNum invD = 1 / Lk[k];
    dinv[k] = invD;
#pragma GCC unroll 16
    for (int i = k - 1; i >= 0; i--) {
      mjtNum scl = -Lk[i]*invD, *Li = L + i*(i + 1)/2;
#pragma GCC unroll 16
      for (int c = 0; c <= i; c++) Li[c] += Lk[c]*scl;
    }
    for (int c = 0; c < k; c++) Lk[c] *= invD;
  }
  return 0;
}

/* mj_factorM when M is a dense lower triangle of a small model (a free vehicle with a serial arm
 * of up to 6 joints): the same operations in the same order as MuJoCo, so the same bits, without
 * the sparse bookkeeping. Returns -1 (mj_factorM then does it, with its clamp and warning) for
 * other sizes, sleeping islands, or a pivot below mjMINVAL. */
static int factor_dense(const mjModel* m, mjData* d) {
  if (m->opt.enableflags & mjENBL_SLEEP) return -1;
  int nv = m->nv;
  if (nv < 6 || nv > 12) return -1;
  memcpy(d->qLD, d->M, m->nC*sizeof(mjtNum));
  switch (nv) {
    case 6: return ldl_dense(d->qLD, d->qLDiagInv, 6);
    case 7: return ldl_dense(d->qLD, d->qLDiagInv, 7);
    case 8: return ldl_dense(d->qLD, d->qLDiagInv, 8);
    case 9: return ldl_dense(d->qLD, d->qLDiagInv, 9);
    case 10: return ldl_dense(d->qLD, d->qLDiagInv, 10);
    case 11: return ldl_dense(d->qLD, d->qLDiagInv, 11);
    default: return ldl_dense(d->qLD, d->qLDiagInv, 12);
  }
}

static inline mjtNum dot6(const mjtNum a[6], const mjtNum b[6]) {
  return a[0]*b[0] + a[1]*b[1] + a[2]*b[2] + a[3]*b[3] + a[4]*b[4] + a[5]*b[5];
}

/* Every body's terms are evaluated from MuJoCo's com-based spatial quantities at c = subtree com
 * of the body's tree (ang; lin), with r = origin - c and R the body's rotation:
 *   nu = R^T [v_c + w x r; w]                         (cvel: body-frame velocity of the origin)
 *   Jdot qvel = R^T [a0 + alpha0 x r; alpha0]          (body-frame acceleration at zero qacc,
 *                                                       layer.py's body_bias)
 * where (alpha0, a0) = sum over the body's chain of cdof_dot qvel (acc0, accumulated down the
 * tree); the w x v terms of mj_jacDot and of the body-frame derivative cancel exactly. */
static void passive(const mjModel* m, mjData* d, int instance) {
  Urvm* u = config(m, d, instance);
  if (!u) return;
  const mjtNum* st = d->plugin_state + m->plugin_stateadr[instance];
  int nv = u->nv, nC = u->nC, nb = u->nb;
  mjtNum vf[3], af[3], afg[3];
  u->cvalid = 0;   /* a new evaluation: a stateful current function is asked again */
  current(u, st, d->time, vf, af);
  for (int i = 0; i < 3; i++) afg[i] = af[i] - m->opt.gravity[i];
  int augment = u->use_am && !(u->have_aug && !memcmp(d->M, u->M_aug, nC*sizeof(mjtNum)));
  memset(u->Fc, 0, 6*nb*sizeof(mjtNum));
  if (augment) for (int k = 0; k < u->nwet0; k++) memset(u->Ic + PK*u->wet0[k], 0, PK*sizeof(mjtNum));
  if (u->use_am) {
    /* acc0 = sum of cdof_dot qvel over each body's chain, down the tree (parents come first) */
    for (int b = 1; b < nb; b++) {
      mjtNum* restrict a = u->acc0 + 6*b;
      int par = m->body_parentid[b], j0 = m->body_dofadr[b], j1 = j0 + m->body_dofnum[b];
      mjtNum s[6] = {0, 0, 0, 0, 0, 0};
      if (par > 0) for (int i = 0; i < 6; i++) s[i] = u->acc0[6*par + i];
      for (int j = j0; j < j1; j++) {
        const mjtNum* restrict cdd = d->cdof_dot + 6*j;
        mjtNum qv = d->qvel[j];
        for (int i = 0; i < 6; i++) s[i] += cdd[i]*qv;
      }
      for (int i = 0; i < 6; i++) a[i] = s[i];
    }
  }

  for (int k = 0; k < u->nbody; k++) {
    const UrvmBody* B = u->bodies + k;
    int b = B->body;
    const mjtNum *R = d->xmat + 9*b, *p = d->xpos + 3*b, *c = d->subtree_com + 3*m->body_rootid[b];
    const mjtNum *cv = d->cvel + 6*b;
    mjtNum r[3], t[6], nur[6], f[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 0; i < 3; i++) r[i] = p[i] - c[i];
    cross3(t, cv, r);
    for (int i = 0; i < 3; i++) t[i] += cv[3+i] - vf[i];     /* origin velocity relative to the water */
    mat3T_vec(nur, R, t);
    mat3T_vec(nur + 3, R, cv);

    if (u->use_am) {
      /* -M_A (Jdot qvel + relative_acceleration_bias) + coriolis_wrench (eq 4.4-4.5); the bias
       * w x v_f - a_f and Jdot qvel taken to the body frame together */
      const mjtNum* a0 = u->acc0 + 6*b;
      mjtNum acc[6], wa[3], wvf[3];
      cross3(wa, a0, r);
      cross3(wvf, cv, vf);
      for (int i = 0; i < 3; i++) wa[i] += a0[3+i] + (wvf[i] - af[i]);
      mat3T_vec(acc, R, wa);
      mat3T_vec(acc + 3, R, a0);
      ma_vec(t, B->MA, B->diag, acc);
      coriolis(f, B->MA, B->diag, nur);
      for (int i = 0; i < 6; i++) f[i] -= t[i];
    }
    if (u->use_drag && B->drag != DRAG_NONE) {
      if (B->drag == DRAG_BOX) box_drag(t, nur, B, u->rho);
      else cylinder_drag(t, nur, B, u);
      for (int i = 0; i < 6; i++) f[i] += t[i];
    }
    if (u->use_buoy) {
      /* m_f (a_f - g) at the centre of buoyancy (eq 4.12-4.13) */
      mjtNum fb[3], mb[3];
      mat3T_vec(fb, R, afg);
      for (int i = 0; i < 3; i++) fb[i] *= B->mf;
      cross3(mb, B->cb, fb);
      for (int i = 0; i < 3; i++) { f[i] += fb[i]; f[3+i] += mb[i]; }
    }
    add_wrench(u->Fc + 6*b, R, r, f);
    if (augment) set_inertia(u->Ic + PK*b, R, r, B->MA, B->diag);
  }

  const mjtNum* w = st + ST_WRENCH;
  if (w[0] || w[1] || w[2] || w[3] || w[4] || w[5]) {
    int vb = u->vehicle;
    const mjtNum *R = d->xmat + 9*vb, *p = d->xpos + 3*vb, *c = d->subtree_com + 3*m->body_rootid[vb];
    mjtNum r[3], f[6], cc[3];
    for (int i = 0; i < 3; i++) r[i] = p[i] - c[i];
    cross3(cc, m->body_ipos + 3*vb, w);
    for (int i = 0; i < 3; i++) { f[i] = w[i]; f[3+i] = w[3+i] + cc[i]; }
    add_wrench(u->Fc + 6*vb, R, r, f);
  }

  /* composite sums up the tree: a dof moves its body's subtree, so J^T f and J^T M_A J of all
   * bodies reduce to cdof^T (subtree sums) - the added-mass twin of MuJoCo's composite-rigid-body */
  for (int b = nb - 1; b > 0; b--) {
    int par = m->body_parentid[b];
    if (par <= 0) continue;
    for (int i = 0; i < 6; i++) u->Fc[6*par + i] += u->Fc[6*b + i];
    if (augment) {
      mjtNum* restrict dst = u->Ic + PK*par;
      const mjtNum* restrict src = u->Ic + PK*b;
      for (int i = 0; i < PK; i++) dst[i] += src[i];
    }
  }
  /* a free joint's translational cdof is [0; e_k]: its products are picks (dtrans) */
  const int* dtrans = u->dtrans;
  for (int j = 0; j < nv; j++) {
    const mjtNum* F = u->Fc + 6*m->dof_bodyid[j];
    d->qfrc_passive[j] += dtrans[j] >= 0 ? F[3 + dtrans[j]] : dot6(d->cdof + 6*j, F);
  }
  if (augment) {
    for (int j = 0; j < nv; j++) {
      const mjtNum* P = u->Ic + PK*m->dof_bodyid[j];
      mjtNum F[6];
      if (dtrans[j] >= 0) packed_col(F, P, dtrans[j]);
      else packed_vec(F, P, d->cdof + 6*j);
      if (u->free3) {
        /* a serial chain on a free joint: row j of the dense triangle holds every dof i <= j;
         * dofs 0-2 are the joint's translations */
        mjtNum* restrict Mj = d->M + j*(j + 1)/2;
        int i = 0;
        for (; i < 3 && i <= j; i++) Mj[i] += F[3 + i];
        for (; i <= j; i++) Mj[i] += dot6(d->cdof + 6*i, F);
        continue;
      }
      for (int q = u->mstart[j]; q < u->mstart[j+1]; q++) {   /* the diagonal, then ancestors */
        int a = u->manc[q];
        d->M[u->mpos[q]] += a < 0 ? F[2 - a] : dot6(d->cdof + a, F);
      }
    }
    if (!u->dense || factor_dense(m, d)) mj_factorM(m, d);
    if (d->nefc) mj_projectConstraint(m, d);
    memcpy(u->M_aug, d->M, nC*sizeof(mjtNum));
    u->have_aug = 1;
  }
}

/* Healey thruster (eq 4.29-4.44, 5.17-5.26): (Omega_dot, u_a_dot, thrust), urvm_mj.thrusters.
 * phi = atan2(u_a, u_p), alpha_e = pi/2 - pitch - phi, theta = phi; the trigonometric functions of
 * phi and 2 alpha_e are taken from (u_p, u_a)/|v| and the double-angle identities. */
static void healey(const UrvmThruster* T, mjtNum rho, mjtNum om, mjtNum ua, mjtNum volt, mjtNum u0,
                   mjtNum* om_dot, mjtNum* ua_dot, mjtNum* thrust) {
  const mjtNum* p = T->p;
  mjtNum up = 0.7*p[H_R]*om/p[H_NGR];
  mjtNum v2 = up*up + ua*ua;
  mjtNum c = 1, s = 0;                     /* cos phi, sin phi; atan2(0, 0) = 0 */
  if (v2 > 0) {
    mjtNum vn = sqrt(v2);
    c = up/vn;
    s = ua/vn;
  }
  mjtNum s2f = 2*s*c, c2f = c*c - s*s;
  mjtNum sin2a = T->s2p*c2f + T->c2p*s2f;      /* sin(2 alpha_e) = sin(2 pitch + 2 phi) */
  mjtNum cos2a = -(T->c2p*c2f - T->s2p*s2f);   /* cos(2 alpha_e) = -cos(2 pitch + 2 phi) */
  mjtNum q = 0.5*rho*v2*p[H_AREA];
  mjtNum lift = q*p[H_CL]*sin2a;
  mjtNum drag = q*p[H_CD]*(1.0 - cos2a);
  mjtNum thr = c*lift - s*drag;
  mjtNum tau_l = 0.7*p[H_R]*(s*lift + c*drag);
  mjtNum ubar = ua - u0;
  *om_dot = -p[H_K1]*om + p[H_K2]*volt - p[H_KH]*tau_l;
  *ua_dot = (-p[H_K4]*ubar*fabs(ubar) + thr)/p[H_K3];
  *thrust = thr;
}

static void act_dot(const mjModel* m, mjData* d, int instance) {
  Urvm* u = config(m, d, instance);
  if (!u || !u->nthr) return;
  const mjtNum* st = d->plugin_state + m->plugin_stateadr[instance];
  mjtNum vf[3], af[3];
  current(u, st, d->time, vf, af);
  for (int k = 0; k < u->nthr; k++) {
    const UrvmThruster* T = u->thr + k;
    if (!u->use_thr) {
      d->act_dot[T->adr] = d->act_dot[T->adr + 1] = 0;
      u->thrust[k] = 0;
      continue;
    }
    /* the site's world velocity from its body's com-based cvel (mj_objectVelocity, world frame) */
    mjtNum vel[3], axis[3], rs[3];
    int b = m->site_bodyid[T->site];
    const mjtNum *S = d->site_xmat + 9*T->site, *cv = d->cvel + 6*b;
    const mjtNum *ps = d->site_xpos + 3*T->site, *c = d->subtree_com + 3*m->body_rootid[b];
    for (int i = 0; i < 3; i++) rs[i] = ps[i] - c[i];
    cross3(vel, cv, rs);
    for (int i = 0; i < 3; i++) vel[i] += cv[3+i];
    for (int i = 0; i < 3; i++) axis[i] = S[3*i]*T->dir[0] + S[3*i+1]*T->dir[1] + S[3*i+2]*T->dir[2];
    mjtNum u0 = (vel[0] - vf[0])*axis[0] + (vel[1] - vf[1])*axis[1] + (vel[2] - vf[2])*axis[2];
    healey(T, u->rho, d->act[T->adr], d->act[T->adr + 1], d->ctrl[T->ctrl], u0,
           d->act_dot + T->adr, d->act_dot + T->adr + 1, u->thrust + k);
  }
}

static void compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  if (capability_bit & mjPLUGIN_PASSIVE) passive(m, d, instance);
  if (capability_bit & mjPLUGIN_ACTUATOR) {
    Urvm* u = (Urvm*) d->plugin_data[instance];   /* act_dot just checked it, same stage */
    if (!u) return;
    for (int k = 0; k < u->nthr; k++) d->actuator_force[u->thr[k].out] = u->thrust[k];
  }
}

static int nstate(const mjModel* m, int instance) {
  (void) m; (void) instance;
  return NSTATE;
}

static int init(const mjModel* m, mjData* d, int instance) {
  char err[1024];
  Urvm* u = (Urvm*) calloc(1, sizeof(Urvm));
  if (!u) return -1;
  if (urvm_parse(m, instance, u, err, sizeof(err))) {
    /* an error, not a warning: the compiler and the Python bindings report its text */
    urvm_free(u);
    mju_error(URVM_PLUGIN_NAME ": %s", err);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t) u;
  /* MuJoCo does not clear plugin_state of a new data: start in still water, no external wrench */
  memset(d->plugin_state + m->plugin_stateadr[instance], 0, NSTATE*sizeof(mjtNum));
  return 0;
}

static void destroy(mjData* d, int instance) {
  urvm_free((Urvm*) d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

/* the guard's memory travels with the data it describes */
static void copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  (void) m;
  Urvm* s = (Urvm*) src->plugin_data[instance];
  Urvm* t = (Urvm*) dest->plugin_data[instance];
  if (!s || !t) return;
  memcpy(t->M_aug, s->M_aug, s->nC*sizeof(mjtNum));
  memcpy(t->thrust, s->thrust, s->nthr*sizeof(mjtNum));
  t->have_aug = s->have_aug;
}

/* mj_resetData keeps the inputs (current, external wrench: the environment, not the vehicle's
 * state; init zeroes them when the data is made) and forgets the guard */
static void reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
  (void) m; (void) instance; (void) plugin_state;
  Urvm* u = (Urvm*) plugin_data;
  if (u) u->have_aug = u->cvalid = 0;
}

/*------------------------------------- exported helpers (ctypes) ----------------------------*/

/* header version this library was compiled against (compare with mj_version()) */
int urvm_mujoco_version(void) { return mjVERSION_HEADER; }

int urvm_nstate(void) { return NSTATE; }
int urvm_max_ramps(void) { return MAX_RAMPS; }

/* Validate a compiled model's annotations for plugin instance `instance` (-1: default flags).
 * Returns 0, or -1 with the reason in err. */
int urvm_check(const mjModel* m, int instance, char* err, int errsz) {
  Urvm* u = (Urvm*) calloc(1, sizeof(Urvm));
  if (!u) return fail(err, errsz, "out of memory");
  int rc = urvm_parse(m, instance, u, err, errsz);
  urvm_free(u);
  return rc;
}

/* drag wrench of the k-th annotated body at body-frame relative velocity nur (tests); -1: no drag */
int urvm_body_drag(const mjModel* m, int k, const mjtNum nur[6], mjtNum out[6]) {
  char err[1024];
  Urvm* u = (Urvm*) calloc(1, sizeof(Urvm));
  int rc = -1;
  if (u && !urvm_parse(m, -1, u, err, sizeof(err)) && k >= 0 && k < u->nbody) {
    const UrvmBody* B = u->bodies + k;
    if (B->drag == DRAG_BOX) { box_drag(out, nur, B, u->rho); rc = 0; }
    if (B->drag == DRAG_CYLINDER) { cylinder_drag(out, nur, B, u); rc = 0; }
  }
  urvm_free(u);
  return rc;
}

/* Set (fn != NULL) or clear a current function on one mjData: fn(t, out) writes the world-frame
 * [v_f; a_f] at time t and returns 0, or nonzero when it failed (see Urvm.cerr). It overrides the
 * plugin-state current of that data only (not copied by mj_copyData); for arbitrary Python current
 * callables. Returns 0, -1 if no plugin. */
int urvm_set_current_fn(mjData* d, int instance, int (*fn)(double, double*)) {
  if (instance < 0 || instance >= d->nplugin) return -1;
  Urvm* u = (Urvm*) d->plugin_data[instance];
  if (!u) return -1;
  u->cfn = fn;
  u->cvalid = u->cerr = 0;
  return 0;
}

/* Whether the current function of this data failed since the flag was last cleared (1/0; -1 if no
 * plugin); clear != 0 clears it. For callers of mj_forward / mj_step outside urvm_step_n. */
int urvm_current_error(mjData* d, int instance, int clear) {
  if (instance < 0 || instance >= d->nplugin) return -1;
  Urvm* u = (Urvm*) d->plugin_data[instance];
  if (!u) return -1;
  int e = u->cerr;
  if (clear) u->cerr = u->cvalid = 0;
  return e;
}

/* A state entry (qpos, qvel, act) beyond this magnitude counts as diverged: a finite 1e124 is no
 * more a simulation than a NaN (urvm_mj.plant.plant.STATE_BOUND, the same bound in Python). */
#define URVM_STATE_BOUND 1e10
double urvm_state_bound(void) { return URVM_STATE_BOUND; }

static int out_of_bounds(const mjtNum* x, int n) {
  for (int i = 0; i < n; i++) if (!(fabs(x[i]) <= URVM_STATE_BOUND)) return 1;   /* NaN too */
  return 0;
}

/* n mj_step calls without leaving C; stops at the first step whose qacc warning fires, whose state
 * is not finite or beyond URVM_STATE_BOUND (*why = 1), or whose current function failed (*why = 2),
 * restores the state before that step (time, qpos, qvel, act, qacc_warmstart; the plugin state is
 * not changed by a step) and returns the number of good steps (n and *why = 0 if none failed;
 * -1: out of memory). For Plant.step: the Python loop costs more than the step. */
int urvm_instance(const mjModel* m);

/* One guarded mj_step (the body of urvm_step_n): 1 if good; 0 if it failed (*why as below), the
 * state before it restored. last: scratch of 1 + nq + 2 nv + na doubles. inst: urvm_instance(m). */
int urvm_step_guarded(const mjModel* m, mjData* d, int inst, mjtNum* last, int* why) {
  int nq = m->nq, nv = m->nv, na = m->na;
  mjtNum *lq = last + 1, *lv = lq + nq, *la = lv + nv, *lw = la + na;
  last[0] = d->time;
  memcpy(lq, d->qpos, nq*sizeof(mjtNum));
  memcpy(lv, d->qvel, nv*sizeof(mjtNum));
  memcpy(la, d->act, na*sizeof(mjtNum));
  memcpy(lw, d->qacc_warmstart, nv*sizeof(mjtNum));
  int warned = d->warning[mjWARN_BADQACC].number;
  mj_step(m, d);
  Urvm* u = inst >= 0 ? (Urvm*) d->plugin_data[inst] : NULL;
  int err = u && u->cerr;
  int bad = d->warning[mjWARN_BADQACC].number != warned || out_of_bounds(d->qpos, nq)
            || out_of_bounds(d->qvel, nv) || out_of_bounds(d->act, na);
  if (err || bad) {
    d->time = last[0];
    memcpy(d->qpos, lq, nq*sizeof(mjtNum));
    memcpy(d->qvel, lv, nv*sizeof(mjtNum));
    memcpy(d->act, la, na*sizeof(mjtNum));
    memcpy(d->qacc_warmstart, lw, nv*sizeof(mjtNum));
    if (u) u->have_aug = u->cvalid = u->cerr = 0;
    *why = err ? 2 : 1;
    return 0;
  }
  return 1;
}

int urvm_step_n(const mjModel* m, mjData* d, int n, int* why) {
  int inst = urvm_instance(m);
  *why = 0;
  mjtNum* last = (mjtNum*) malloc((1 + m->nq + 2*m->nv + m->na)*sizeof(mjtNum));
  if (!last) return -1;
  for (int k = 0; k < n; k++) {
    if (!urvm_step_guarded(m, d, inst, last, why)) {
      free(last);
      return k;
    }
  }
  free(last);
  return n;
}

/* The world-frame current [v_f a_f] this data's plugin applies at time t (out: 6). 0; 1 if the data's
 * current function failed (out zero, the failure flagged as in a step); -1 without the plugin. */
int urvm_current_at(const mjModel* m, mjData* d, double t, double* out) {
  int inst = urvm_instance(m);
  memset(out, 0, 6*sizeof(double));
  if (inst < 0 || !d->plugin_data[inst]) return -1;
  Urvm* u = (Urvm*) d->plugin_data[inst];
  current(u, d->plugin_state + m->plugin_stateadr[inst], t, out, out + 3);
  return u->cerr ? 1 : 0;
}

/* index of this plugin's instance in a compiled model, -1 if none */
int urvm_instance(const mjModel* m) {
  for (int i = 0; i < m->nplugin; i++) {
    const mjpPlugin* p = mjp_getPluginAtSlot(m->plugin[i]);
    if (p && p->name && !strcmp(p->name, URVM_PLUGIN_NAME)) return i;
  }
  return -1;
}

/*------------------------------------- the process-wide callback dispatcher -----------------*/
/* MuJoCo's mjcb_passive, mjcb_act_dyn and mjcb_act_bias are process-global. urvm_mj installs
 * urvm_cb_passive/act_dyn/act_bias once, permanently (mujoco.set_mjcb_* accept ctypes pointers to
 * C functions and store them as they are: no Python, no GIL). They forward to the Python layer only
 * for the models registered here (Python-backend Plants) and return at once, with what MuJoCo does
 * without a callback, for every other model: native Plants, mujoco.rollout copies, the temporary
 * models of a compilation. Readers take no lock (atomic slots); writers serialise on a spinlock
 * (they are rare: one per Plant built or freed). The Python callbacks (ctypes, which take the GIL)
 * report failure by returning nonzero: the forces they owed become NaN, so the step cannot look
 * sane, and the Python side raises the recorded exception after MuJoCo returns. */
#include <stdatomic.h>

enum { URVM_MAX_PY_MODELS = 4096 };
typedef int (*urvm_py_passive_fn)(const mjModel* m, mjData* d);
typedef int (*urvm_py_act_fn)(const mjModel* m, mjData* d, int id, int bias, mjtNum* out);

static _Atomic(const mjModel*) py_models[URVM_MAX_PY_MODELS];
static atomic_int py_nmodel, py_hwm;           /* registered count; slots in use are below hwm */
static atomic_flag py_lock = ATOMIC_FLAG_INIT;
static _Atomic(urvm_py_passive_fn) py_passive;
static _Atomic(urvm_py_act_fn) py_act;

static int py_owned(const mjModel* m) {
  if (!atomic_load_explicit(&py_nmodel, memory_order_acquire)) return 0;
  int n = atomic_load_explicit(&py_hwm, memory_order_acquire);
  for (int i = 0; i < n; i++) if (atomic_load_explicit(py_models + i, memory_order_acquire) == m) return 1;
  return 0;
}

/* the Python layer's entry points (set once, before any model is registered) */
void urvm_dispatch_set_python(urvm_py_passive_fn passive_fn, urvm_py_act_fn act_fn) {
  atomic_store(&py_passive, passive_fn);
  atomic_store(&py_act, act_fn);
}

/* route m's callbacks to Python (0), or -1 when URVM_MAX_PY_MODELS models are registered */
int urvm_dispatch_register(const mjModel* m) {
  while (atomic_flag_test_and_set_explicit(&py_lock, memory_order_acquire)) {}
  int rc = -1, n = atomic_load(&py_hwm);
  for (int i = 0; i < n && rc; i++) {
    if (atomic_load(py_models + i) == m) rc = 0;
  }
  for (int i = 0; i < n && rc; i++) {
    if (!atomic_load(py_models + i)) { atomic_store(py_models + i, m); rc = 0; atomic_fetch_add(&py_nmodel, 1); }
  }
  if (rc && n < URVM_MAX_PY_MODELS) {
    atomic_store(py_models + n, m);
    atomic_fetch_add(&py_nmodel, 1);
    atomic_store(&py_hwm, n + 1);
    rc = 0;
  }
  atomic_flag_clear_explicit(&py_lock, memory_order_release);
  return rc;
}

/* stop routing m's callbacks to Python; returns the number of models still registered */
int urvm_dispatch_unregister(const mjModel* m) {
  while (atomic_flag_test_and_set_explicit(&py_lock, memory_order_acquire)) {}
  int n = atomic_load(&py_hwm);
  for (int i = 0; i < n; i++) {
    if (atomic_load(py_models + i) == m) { atomic_store(py_models + i, NULL); atomic_fetch_sub(&py_nmodel, 1); }
  }
  while (n > 0 && !atomic_load(py_models + n - 1)) n--;
  atomic_store(&py_hwm, n);
  int left = atomic_load(&py_nmodel);
  atomic_flag_clear_explicit(&py_lock, memory_order_release);
  return left;
}

int urvm_dispatch_registered(const mjModel* m) { return py_owned(m); }

void urvm_cb_passive(const mjModel* m, mjData* d) {
  if (!py_owned(m)) return;
  urvm_py_passive_fn f = atomic_load(&py_passive);
  if (!f || f(m, d)) for (int i = 0; i < m->nv; i++) d->qfrc_passive[i] = NAN;
}

static mjtNum act_callback(const mjModel* m, const mjData* d, int id, int bias) {
  if (!py_owned(m)) return 0;   /* = no callback: act_dot of actnum-1 actuators 0, bias 0 */
  mjtNum out = 0;
  urvm_py_act_fn f = atomic_load(&py_act);
  if (!f || f(m, (mjData*) d, id, bias, &out)) {
    out = NAN;
    int adr = m->actuator_actadr[id];
    /* MuJoCo hands act callbacks a const mjData, but higher-order dynamics must write act_dot */
    for (int k = 0; !bias && adr >= 0 && k < m->actuator_actnum[id]; k++) ((mjData*) d)->act_dot[adr + k] = NAN;
  }
  return out;
}

mjtNum urvm_cb_act_dyn(const mjModel* m, const mjData* d, int id) { return act_callback(m, d, id, 0); }
mjtNum urvm_cb_act_bias(const mjModel* m, const mjData* d, int id) { return act_callback(m, d, id, 1); }

/*------------------------------------- the parser's tables, for the tests -------------------*/
/* the annotation fields and the Healey order this parser knows, checked against the Python schema
 * (tests/native/test_field_tables.py); NULL past the end */
_Static_assert(sizeof(HEALEY_ORDER) / sizeof(HEALEY_ORDER[0]) == H_N, "HEALEY_ORDER must name the H_N parameters");

const char* urvm_body_field(int i) {
  int n = (int) (sizeof(BODY_FIELDS) / sizeof(BODY_FIELDS[0])) - 1;   /* NULL-terminated */
  return i >= 0 && i < n ? BODY_FIELDS[i] : NULL;
}

const char* urvm_body_text_field(int i) {
  int n = (int) (sizeof(BODY_TEXT_FIELDS) / sizeof(BODY_TEXT_FIELDS[0])) - 1;
  return i >= 0 && i < n ? BODY_TEXT_FIELDS[i] : NULL;
}

const char* urvm_healey_name(int i) { return i >= 0 && i < H_N ? HEALEY_ORDER[i] : NULL; }

static const char* ATTRIBUTES[] = {"added_mass", "drag", "buoyancy", "thrusters", "gauss_points"};

const char* urvm_attribute(int i) {
  int n = (int) (sizeof(ATTRIBUTES) / sizeof(ATTRIBUTES[0]));
  return i >= 0 && i < n ? ATTRIBUTES[i] : NULL;
}

mjPLUGIN_LIB_INIT(urvm_hydro) {
  if (mj_version() != mjVERSION_HEADER) {
    mju_warning(URVM_PLUGIN_NAME " was built against MuJoCo %d but runs with %d (%s); not registered. "
                "Rebuild urvm-mj against this MuJoCo.", mjVERSION_HEADER, mj_version(), mj_versionString());
    return;
  }
  mjpPlugin p;
  mjp_defaultPlugin(&p);
  p.name = URVM_PLUGIN_NAME;
  p.capabilityflags = mjPLUGIN_PASSIVE | mjPLUGIN_ACTUATOR;
  p.nattribute = sizeof(ATTRIBUTES) / sizeof(ATTRIBUTES[0]);
  p.attributes = ATTRIBUTES;
  p.nstate = nstate;
  p.init = init;
  p.destroy = destroy;
  p.copy = copy;
  p.reset = reset;
  p.compute = compute;
  p.actuator_act_dot = act_dot;
  mjp_registerPlugin(&p);
}
