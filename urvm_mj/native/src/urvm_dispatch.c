/* urvm_dispatch: the process-wide callback registry (see urvm_dispatch.h). Readers take no lock
 * (atomic slots); writers serialise on a spinlock (they are rare: one per Plant built or freed). The
 * Python callbacks (ctypes, which take the GIL) report failure by returning nonzero: the forces they
 * owed become NaN, so the step cannot look sane, and the Python side raises the recorded exception
 * after MuJoCo returns. */
#include "urvm_dispatch.h"

#include <math.h>
#include <stdatomic.h>
#include <stddef.h>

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

void urvm_dispatch_set_python(urvm_py_passive_fn passive_fn, urvm_py_act_fn act_fn) {
  atomic_store(&py_passive, passive_fn);
  atomic_store(&py_act, act_fn);
}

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

