/* The closed loop without Python per step (urvm_mj.loop): plant steps (mj_step with the urvm.hydro
 * plugin, guarded as urvm_step_n guards them), the pilot's joint torques (a table sampled at the plant
 * steps, or the built-in profile families of urvm_mj.scenarios), the thruster voltages from a
 * compiled station keeper (urvm_control.c) at its period with a zero-order hold, or from its
 * low-level driver alone (a wrench or a thrust demand), and the raw samples a run records.
 *
 * It does what urvm_mj.experiments.station_keeping.run_case does per step, in its order:
 *   t = d->time; tau = pilot(t); volts = keeper(Measurement(t, eta, nu, q, qd, tau, Omega, current));
 *   record every record_every steps (and the last); step with (tau, volts) unless it was the last.
 * The Measurement is built here from qpos/qvel exactly as urvm_mj.state.free_joint_to_fossen builds
 * it (same operations in the same order); a known current is the one the plugin applies at t.
 *
 * One UrvmLoop per run: runs share nothing (their own mjData, controller and buffers), so K loops
 * stepped on any number of threads give the bits of each run alone. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "urvm_control.h"
#include "urvm_env.h"
#include "urvm_layout.h"
#include "urvm_loop.h"
#include "urvm_plugin.h"
#include "urvm_pool.h"
#include "urvm_state.h"
#include "urvm_step.h"

#define LOOP_ABI 2
#define LOOP_STATE_BOUND URVM_STATE_BOUND   /* a voltage beyond the plant's state bound: diverged */

/* the layout table of UrvmLoop (urvm_layout.h): Python's ctypes view is built from it */
#define LF(f, t) URVM_SFIELD(UrvmLoop, f, t)
static const UrvmLayoutField loop_fields[] = {
  LF(m, URVM_LT_PTR), LF(d, URVM_LT_PTR), LF(n, URVM_LT_INT), LF(h, URVM_LT_INT), LF(free_base, URVM_LT_INT),
  LF(record_every, URVM_LT_INT), LF(q_adr, URVM_LT_PTR), LF(v_adr, URVM_LT_PTR), LF(thr_act, URVM_LT_PTR),
  LF(thr_adr, URVM_LT_PTR), LF(pilot_kind, URVM_LT_INT), LF(pilot_rows, URVM_LT_INT), LF(pilot, URVM_LT_PTR),
  LF(volt_kind, URVM_LT_INT), LF(hold, URVM_LT_INT), LF(with_u0, URVM_LT_INT), LF(current_known, URVM_LT_INT),
  LF(ctl, URVM_LT_PTR), LF(cmd, URVM_LT_PTR), LF(volts, URVM_LT_PTR), LF(sense, URVM_LT_PTR),
  LF(sensors, URVM_LT_PTR), LF(rec_state, URVM_LT_PTR), LF(rec_input, URVM_LT_PTR), LF(rec_diag, URVM_LT_PTR),
  LF(ndiag, URVM_LT_INT), LF(rec_cap, URVM_LT_INT), LF(nrec, URVM_LT_INT), LF(tv, URVM_LT_PTR),
  LF(last_wrench, URVM_LT_PTR), LF(has_last_wrench, URVM_LT_INT), LF(k, URVM_LT_INT64),
  LF(n_total, URVM_LT_INT64), LF(why, URVM_LT_INT), LF(code, URVM_LT_INT), LF(work, URVM_LT_PTR),
  LF(tau_out, URVM_LT_PTR), LF(forward_after, URVM_LT_INT),
};
#undef LF
const UrvmLayout urvm_layout_loop = URVM_STRUCT_LAYOUT("loop", UrvmLoop, loop_fields);

int urvm_loop_abi(void) { return LOOP_ABI; }
int urvm_loop_struct_size(void) { return (int)sizeof(UrvmLoop); }

static void pilot(const UrvmLoop* L, double t, long long k, double* tau) {
  int n = L->n;
  const double* P = L->pilot;
  switch (L->pilot_kind) {
    case PILOT_TABLE: {
      long long r = k < L->pilot_rows ? k : L->pilot_rows - 1;
      memcpy(tau, P + (size_t)r*n, (size_t)n*sizeof(double));
      return;
    }
    case PILOT_PIECEWISE: {          /* PiecewiseTorque: taus[#breaks < t] (searchsorted side left) */
      int nb = (int)P[0], i = 0;
      while (i < nb && P[1 + i] < t) i++;
      memcpy(tau, P + 1 + nb + (size_t)i*n, (size_t)n*sizeof(double));
      return;
    }
    case PILOT_SINUSOID: {           /* SinusoidTorque: off + a sin(2 pi f t + phase) */
      const double pi = 3.14159265358979323846;
      for (int j = 0; j < n; j++) tau[j] = P[3*n + j] + P[j]*sin(2*pi*P[n + j]*t + P[2*n + j]);
      return;
    }
    default:
      for (int j = 0; j < n; j++) tau[j] = 0.0;
  }
}

/* The keeper's measurement input [t, eta 6, nu 6, q n, qd n, tau n, Omega h, has_current, v_f, a_f] */
static int measure(UrvmLoop* L, double t, const double* tau, double* in) {
  const mjModel* m = L->m;
  mjData* d = L->d;
  int n = L->n, h = L->h;
  in[0] = t;
  if (L->free_base) urvm_fossen(d->qpos, d->qvel, in + 1, in + 7, NULL);
  else for (int i = 1; i < 13; i++) in[i] = 0.0;
  double *q = in + 13, *qd = q + n, *tq = qd + n, *om = tq + n, *cur = om + h;
  for (int j = 0; j < n; j++) { q[j] = d->qpos[L->q_adr[j]]; qd[j] = d->qvel[L->v_adr[j]]; tq[j] = tau[j]; }
  for (int j = 0; j < h; j++) om[j] = d->act[L->thr_adr[j]];
  cur[0] = 0.0;
  for (int i = 1; i < 7; i++) cur[i] = 0.0;
  if (L->current_known) {
    cur[0] = 1.0;
    if (urvm_current_at(m, d, t, cur + 1) > 0) return WHY_CURRENT;
  }
  /* a Measurement holds finite numbers only (Python refuses one naming the field) */
  for (int i = 0; i < 13 + 3*n + h + 7; i++) if (!isfinite(in[i])) return WHY_MEASUREMENT;
  return WHY_OK;
}

static int voltages(UrvmLoop* L, double t, const double* tau, double* in, double* sensed) {
  int n = L->n, h = L->h;
  int insize = 13 + 3*n + h + 7, nt = 12 + 2*n + h;
  if (L->volt_kind == VOLT_KEEPER) {
    int why = measure(L, t, tau, in);
    if (why) return why;
    const double* use = in;
    /* the sensors are sampled only where the keeper recomputes; elsewhere the keeper holds (and hands
     * back, into L->volts, which a continued run starts without) its voltages, as SensedKeeper does */
    if (L->sense && urvm_ctl_due(L->ctl, t)) {
      /* the sensors see the truth [eta, nu, q, qd, Omega] (the commanded tau and the current are not
       * measured by them) and give what the keeper sees instead */
      double* truth = sensed + insize;
      double* meas = truth + nt;
      memcpy(truth, in + 1, (size_t)(12 + 2*n)*sizeof(double));
      memcpy(truth + 12 + 2*n, in + 13 + 3*n, (size_t)h*sizeof(double));
      if (L->sense(L->sensors, t, truth, meas, nt)) return WHY_SENSORS;
      memcpy(sensed, in, (size_t)insize*sizeof(double));
      memcpy(sensed + 1, meas, (size_t)(12 + 2*n)*sizeof(double));
      memcpy(sensed + 13 + 3*n, meas + 12 + 2*n, (size_t)h*sizeof(double));
      use = sensed;
      /* what the sensors make of the truth is a Measurement too (the Python loop refuses a non-finite
       * one naming the field); `sensed` keeps it for the caller to say which */
      for (int i = 0; i < nt; i++) if (!isfinite(meas[i])) return WHY_MEASUREMENT;
    }
    int updated = 0;
    int rc = urvm_ctl_call(L->ctl, use, L->volts, &updated);
    if (rc) { L->code = rc; return WHY_CONTROLLER; }
    return WHY_OK;
  }
  if (L->volt_kind == VOLT_WRENCH || L->volt_kind == VOLT_THRUST) {
    if (L->k % L->hold) return WHY_OK;
    int why = measure(L, t, tau, in);
    if (why) return why;
    int rc = urvm_ctl_drive(L->ctl, t, in + 1, in + 7, in + 13 + 3*L->n, L->cmd, L->volt_kind == VOLT_WRENCH,
                            L->with_u0, L->volts);
    if (rc) { L->code = rc; return WHY_CONTROLLER; }
  }
  return WHY_OK;
}

/* Steps the loop from index L->k up to (not including) k_end; an index <= n_total records when due,
 * an index < n_total steps. Returns WHY_OK, or the failure (L->why; L->k is then the failed index and
 * the plant is at its state at that index). The GIL is released by ctypes around this call. */
int urvm_loop_run(UrvmLoop* L, long long k_end, int wrench_offset) {
  const mjModel* m = L->m;
  mjData* d = L->d;
  int n = L->n, h = L->h, nq = m->nq, nv = m->nv, na = m->na;
  int inst = urvm_instance(m);
  int insize = 13 + 3*n + h + 7;
  double* last = L->work;
  double* in = last + 1 + nq + 2*nv + na;
  double* sensed = in + insize;
  double tau[64];
  if (n > 64) { L->why = WHY_MEMORY; return L->why; }
  L->why = WHY_OK;
  for (; L->k < k_end; L->k++) {
    long long k = L->k;
    double t = d->time;
    pilot(L, t, k, tau);
    int why = voltages(L, t, tau, in, sensed);
    if (why) { L->why = why; break; }
    if (L->volt_kind == VOLT_KEEPER && L->tv) {      /* StationKeeper.last["wrench_cmd"] of this step */
      const double* w = urvm_ctl_diag(L->ctl) + wrench_offset;
      if (L->has_last_wrench)
        for (int i = 0; i < 6; i++) L->tv[i] += fabs(w[i] - L->last_wrench[i]);
      memcpy(L->last_wrench, w, 6*sizeof(double));
      L->has_last_wrench = 1;
    }
    for (int j = 0; j < h; j++)
      if (!(fabs(L->volts[j]) <= LOOP_STATE_BOUND)) { L->why = WHY_VOLTAGE; L->code = j; break; }
    if (L->why) break;
    if (L->record_every > 0 && (k % L->record_every == 0 || k == L->n_total) && L->nrec < L->rec_cap) {
      double* r = L->rec_state + (size_t)L->nrec*(1 + nq + nv + na);
      r[0] = t;
      memcpy(r + 1, d->qpos, (size_t)nq*sizeof(double));
      memcpy(r + 1 + nq, d->qvel, (size_t)nv*sizeof(double));
      memcpy(r + 1 + nq + nv, d->act, (size_t)na*sizeof(double));
      double* u = L->rec_input + (size_t)L->nrec*(n + h);
      memcpy(u, tau, (size_t)n*sizeof(double));
      memcpy(u + n, L->volts, (size_t)h*sizeof(double));
      if (L->rec_diag && L->ctl)
        memcpy(L->rec_diag + (size_t)L->nrec*L->ndiag, urvm_ctl_diag(L->ctl), (size_t)L->ndiag*sizeof(double));
      L->nrec++;
    }
    if (k >= L->n_total) continue;
    for (int j = 0; j < n; j++) d->qfrc_applied[L->v_adr[j]] = tau[j];
    for (int j = 0; j < h; j++) d->ctrl[L->thr_act[j]] = L->volts[j];
    if (!urvm_step_guarded(m, d, inst, last, &why)) { L->why = why == 2 ? WHY_CURRENT : WHY_DIVERGED; break; }
  }
  /* the pilot where the run stopped: after the last step, or at the failed index (its step undone) */
  if (L->tau_out) pilot(L, d->time, L->k, L->tau_out);
  if (L->why) return L->why;
  if (L->forward_after) {
    int warned = d->warning[mjWARN_BADQACC].number;
    mj_forward(m, d);
    if (d->warning[mjWARN_BADQACC].number != warned) { L->why = WHY_DIVERGED; return L->why; }
  }
  return WHY_OK;
}

typedef struct {
  UrvmLoop** loops;
  int count, threads;
  long long nstep;
  int* whys;
  const double* in;
  int in_width;
  double* obs;
  int obs_width;
  const double* refs;
  const double* params;
} Batch;

static int station_obs_width(const UrvmLoop* L) { return URVM_OBS_WIDTH(L->n, L->h); }

/* Loop i of the batch: its input row (the held voltages, or the driver's demand) into its buffer, its
 * nstep steps, then its station-keeping observation and reward (urvm_env.c) into its output row. */
static void batch_one(const Batch* b, int i) {
  UrvmLoop* L = b->loops[i];
  if (b->in) {
    double* dst = L->volt_kind == VOLT_HELD ? L->volts : (double*)L->cmd;
    memcpy(dst, b->in + (size_t)i*b->in_width, (size_t)b->in_width*sizeof(double));
  }
  b->whys[i] = urvm_loop_run(L, L->k + b->nstep, 0);
  if (b->obs && !b->whys[i]) {
    const mjData* d = L->d;
    urvm_env_station_obs(d->qpos, d->qvel, d->act, L->free_base, L->q_adr, L->v_adr, L->thr_adr, L->n, L->h,
                         b->refs + (size_t)i*OBS_REF, L->tau_out, b->params, b->obs + (size_t)i*b->obs_width);
  }
}

/* Chunk c of `threads` contiguous chunks (numpy.array_split's: the first count % threads one longer). */
static void batch_chunk(void* ctx, int c) {
  const Batch* b = ctx;
  int base = b->count / b->threads, extra = b->count % b->threads;
  int start = c*base + (c < extra ? c : extra), len = base + (c < extra);
  for (int i = start; i < start + len; i++) batch_one(b, i);
}

/* A batch of loops (the copies of a batched env), nstep steps each, split over `threads` threads
 * (urvm_pool.c; chunk 0 on the calling thread). whys[i]: loop i's urvm_loop_run result. `in` (count x
 * in_width, or NULL): row i is loop i's held voltages (h) or its driver's demand (6 or h), written before
 * it steps; `obs` (count x obs_width, or NULL): row i receives loop i's station-keeping observation and
 * reward after a good run, from refs row i (eta0, quat0) and params (urvm_env.c). Returns how many
 * failed, or -1 (nothing run) for a width that does not fit a loop, missing refs or threads < 1. */
int urvm_loop_run_batch(UrvmLoop** loops, int count, long long nstep, int* whys, int threads,
                        const double* in, int in_width, double* obs, int obs_width, const double* refs,
                        const double* params) {
  if (threads < 1 || (obs && (!refs || !params))) return -1;
  for (int i = 0; i < count; i++) {
    const UrvmLoop* L = loops[i];
    int want_in = L->volt_kind == VOLT_WRENCH ? 6 : L->h;
    if (in && (in_width != want_in || L->volt_kind == VOLT_KEEPER || (L->volt_kind != VOLT_HELD && !L->cmd)))
      return -1;
    if (obs && (obs_width != station_obs_width(L) || !L->tau_out)) return -1;
  }
  Batch b = {loops, count, threads > count ? (count ? count : 1) : threads, nstep, whys, in, in_width, obs,
             obs_width, refs, params};
  urvm_pool_run(b.threads, batch_chunk, &b);
  int bad = 0;
  for (int i = 0; i < count; i++) bad += whys[i] != 0;
  return bad;
}
