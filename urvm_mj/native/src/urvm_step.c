/* urvm_step: guarded stepping (see urvm_step.h). */
#include "urvm_step.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "urvm_plugin.h"

double urvm_state_bound(void) { return URVM_STATE_BOUND; }

static int out_of_bounds(const mjtNum* x, int n) {
  for (int i = 0; i < n; i++) if (!(fabs(x[i]) <= URVM_STATE_BOUND)) return 1;   /* NaN too */
  return 0;
}

int urvm_step_scratch_size(const mjModel* m) { return 1 + m->nq + 2*m->nv + m->na; }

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
  int err = inst >= 0 && urvm_current_error(d, inst, 0) == 1;
  int bad = d->warning[mjWARN_BADQACC].number != warned || out_of_bounds(d->qpos, nq)
            || out_of_bounds(d->qvel, nv) || out_of_bounds(d->act, na);
  if (err || bad) {
    d->time = last[0];
    memcpy(d->qpos, lq, nq*sizeof(mjtNum));
    memcpy(d->qvel, lv, nv*sizeof(mjtNum));
    memcpy(d->act, la, na*sizeof(mjtNum));
    memcpy(d->qacc_warmstart, lw, nv*sizeof(mjtNum));
    if (inst >= 0) urvm_plugin_forget(d, inst);
    *why = err ? 2 : 1;
    return 0;
  }
  return 1;
}

int urvm_step_n(const mjModel* m, mjData* d, int n, int* why) {
  int inst = urvm_instance(m);
  *why = 0;
  mjtNum* last = (mjtNum*) malloc(urvm_step_scratch_size(m)*sizeof(mjtNum));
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
