/* The pool-replay loop without Python per step (urvm_mj.loop.replay): per plant step
 * the joint servo of urvm_mj/control/servo.py (JointServo.torque, operation for operation) drives the
 * arm to a reference table sampled at the plant steps, an optional linear vehicle drag is applied as
 * an external wrench held over the step, and the plant steps guarded as urvm_step_n guards it.
 *
 * It does what urvm_mj.experiments.pool_replay's Python loop does per step index k, in its order:
 *   (eta, nu) = fossen(qpos, qvel); tau = servo(q, qd, q_ref[k], qd_ref[k]);
 *   record [t, qpos, qvel, tau] when k % every == 0; unless k is the last index:
 *   qfrc_applied[arm] = tau, wrench = at_com(-lin * nu), one guarded step.
 *
 * A job carries everything of one trial, including its full integration state between calls
 * (mjSTATE_INTEGRATION: what the next step depends on), so a job advances on whichever mjData its
 * chunk lends it: a call sets the job's state into the data, steps, and saves it back. The bits of a
 * trial are therefore the same whatever data, thread or call split it runs on. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "urvm_replay.h"

#include "urvm_layout.h"
#include "urvm_math.h"
#include "urvm_plugin.h"
#include "urvm_pool.h"
#include "urvm_state.h"
#include "urvm_step.h"

/* the layout table of UrvmReplay (Python's ctypes view of a job) */
#define RF(f, t) URVM_SFIELD(UrvmReplay, f, t)
static const UrvmLayoutField replay_fields[] = {
  RF(m, URVM_LT_PTR), RF(state, URVM_LT_PTR), RF(n, URVM_LT_INT), RF(every, URVM_LT_INT),
  RF(q_adr, URVM_LT_PTR), RF(v_adr, URVM_LT_PTR), RF(kp, URVM_LT_PTR), RF(kd, URVM_LT_PTR),
  RF(ki, URVM_LT_PTR), RF(tau_max, URVM_LT_PTR), RF(dt, URVM_LT_DOUBLE), RF(s, URVM_LT_PTR),
  RF(q_ref, URVM_LT_PTR), RF(qd_ref, URVM_LT_PTR), RF(lin, URVM_LT_PTR), RF(com, URVM_LT_PTR),
  RF(rec, URVM_LT_PTR), RF(rec_cap, URVM_LT_INT), RF(nrec, URVM_LT_INT), RF(k, URVM_LT_INT64),
  RF(n_total, URVM_LT_INT64), RF(why, URVM_LT_INT),
};
#undef RF
const UrvmLayout urvm_layout_replay = URVM_STRUCT_LAYOUT("replay", UrvmReplay, replay_fields);

int urvm_replay_abi(void) { return URVM_REPLAY_ABI; }
int urvm_replay_struct_size(void) { return (int)sizeof(UrvmReplay); }

/* numpy.sign, NaN included (NaN != anything) */
static double sgn(double x) { return x > 0 ? 1.0 : x < 0 ? -1.0 : x == 0 ? 0.0 : NAN; }

/* JointServo.torque (urvm_mj/control/servo.py), the same operations in the same order */
static void servo(const UrvmReplay* J, const double* q, const double* qd, const double* q_ref,
                  const double* qd_ref, double* tau) {
  for (int i = 0; i < J->n; i++) {
    double tm = J->tau_max[i], ki = J->ki[i], s = J->s[i];
    double e = q_ref[i] - q[i];
    double pd = J->kp[i]*e + J->kd[i]*(qd_ref[i] - qd[i]);
    double s_new = s + e*J->dt;
    double raw = pd + ki*s_new;
    double t = clip(raw, -tm, tm);
    int keep = raw == t || sgn(e) != sgn(raw);
    if (!keep) s_new = s;
    double bound = ki > 0 ? tm/ki : INFINITY;
    J->s[i] = clip(s_new, -bound, bound);
    tau[i] = clip(pd + ki*J->s[i], -tm, tm);
  }
}

/* pool_replay._at_com(-lin * nu, com): the linear damping -D nu (a test load of the replay, not one
 * of the plant's laws) at the vehicle origin, about the CoM */
static void drag_at_com(const double* lin, const double* com, const double* nu, double* w) {
  double f[6], s[3] = {-com[0], -com[1], -com[2]};
  for (int i = 0; i < 6; i++) f[i] = -lin[i]*nu[i];
  wrench_shift(w, f, s);
}

/* Advances job J on data d from index J->k up to (not including) k_end (and at most to n_total, the
 * last index, which is recorded and not stepped). Returns URVM_RWHY_OK or the failure (also J->why). */
int urvm_replay_run(UrvmReplay* J, mjData* d, long long k_end) {
  const mjModel* m = J->m;
  int n = J->n, nq = m->nq, nv = m->nv;
  int width = 1 + nq + nv + n;
  int inst = urvm_instance(m);
  if (inst < 0) return J->why = URVM_RWHY_PLUGIN;
  if (n > URVM_REPLAY_MAX_JOINTS || nq < 7 || nv < 6 || J->every < 1) return J->why = URVM_RWHY_SIZE;
  mjtNum* last = (mjtNum*) malloc(urvm_step_scratch_size(m)*sizeof(mjtNum));
  if (!last) return J->why = URVM_RWHY_MEMORY;
  double* wrench = d->plugin_state + m->plugin_stateadr[inst];
  double q[URVM_REPLAY_MAX_JOINTS], qd[URVM_REPLAY_MAX_JOINTS], tau[URVM_REPLAY_MAX_JOINTS], eta[6], nu[6];
  mj_setState(m, d, J->state, mjSTATE_INTEGRATION);
  J->why = URVM_RWHY_OK;
  if (k_end > J->n_total + 1) k_end = J->n_total + 1;
  for (; J->k < k_end; J->k++) {
    long long k = J->k;
    urvm_fossen(d->qpos, d->qvel, eta, nu, NULL);
    for (int j = 0; j < n; j++) { q[j] = d->qpos[J->q_adr[j]]; qd[j] = d->qvel[J->v_adr[j]]; }
    servo(J, q, qd, J->q_ref + (size_t)k*n, J->qd_ref + (size_t)k*n, tau);
    if (k % J->every == 0 && J->nrec < J->rec_cap) {
      double* r = J->rec + (size_t)J->nrec*width;
      r[0] = d->time;
      memcpy(r + 1, d->qpos, (size_t)nq*sizeof(double));
      memcpy(r + 1 + nq, d->qvel, (size_t)nv*sizeof(double));
      memcpy(r + 1 + nq + nv, tau, (size_t)n*sizeof(double));
      J->nrec++;
    }
    if (k >= J->n_total) continue;
    /* Plant.step's inputs: every applied force zero but the arm's torques; no thruster voltage */
    memset(d->qfrc_applied, 0, (size_t)nv*sizeof(mjtNum));
    for (int j = 0; j < n; j++) d->qfrc_applied[J->v_adr[j]] = tau[j];
    if (m->nu) memset(d->ctrl, 0, (size_t)m->nu*sizeof(mjtNum));
    if (J->lin) drag_at_com(J->lin, J->com, nu, wrench);
    else memset(wrench, 0, 6*sizeof(double));
    int why = 0;
    if (!urvm_step_guarded(m, d, inst, last, &why)) {
      J->why = why == 2 ? URVM_RWHY_CURRENT : URVM_RWHY_DIVERGED;
      break;
    }
  }
  mj_getState(m, d, J->state, mjSTATE_INTEGRATION);
  free(last);
  return J->why;
}

typedef struct {
  UrvmReplay** jobs;
  mjData** datas;
  int count, threads;
  long long nstep;
  int* whys;
} ReplayBatch;

/* Chunk c of `threads` contiguous chunks (numpy.array_split's: the first count % threads one longer),
 * each on its own data datas[c] */
static void replay_chunk(void* ctx, int c) {
  const ReplayBatch* b = ctx;
  int base = b->count / b->threads, extra = b->count % b->threads;
  int start = c*base + (c < extra ? c : extra), len = base + (c < extra);
  for (int i = start; i < start + len; i++) {
    UrvmReplay* J = b->jobs[i];
    b->whys[i] = urvm_replay_run(J, b->datas[c], J->k + b->nstep);
  }
}

/* Every job advanced by nstep indices (urvm_replay_run), split over `threads` threads of the pool
 * (urvm_pool.c; chunk 0 on the calling thread); datas: `threads` mjData of the jobs' model (one per
 * chunk; a job's result does not depend on which). whys[i]: job i's result. Returns how many failed,
 * or -1 (nothing run) for threads < 1 or nstep < 1. */
int urvm_replay_run_batch(UrvmReplay** jobs, mjData** datas, int count, long long nstep, int* whys,
                          int threads) {
  if (threads < 1 || nstep < 1) return -1;
  ReplayBatch b = {jobs, datas, count, threads > count ? (count ? count : 1) : threads, nstep, whys};
  urvm_pool_run(b.threads, replay_chunk, &b);
  int bad = 0;
  for (int i = 0; i < count; i++) bad += whys[i] != 0;
  return bad;
}
