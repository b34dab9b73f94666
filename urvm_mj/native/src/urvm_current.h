/* urvm_current.h: the plugin's per-mjData inputs (plugin_state) and the current they describe.
 *
 * plugin_state (so mj_copyData, mj_getState/mj_setState with mjSTATE_PLUGIN and mujoco.rollout carry
 * it): the external body-frame wrench at the vehicle CoM and the current as
 *   v_f(t) = v0 + sum_k s_k(t) V_k,  a_f(t) = sum_k s_k'(t) V_k
 * with s_k a C1 smoothstep from start_k over ramp_k seconds (ramp 0: ideal step). Constant, Step and
 * Pulse currents of urvm_mj.hydro are exactly of this form. A current function set on one mjData
 * (urvm_set_current_fn) overrides the ramps of that data. */
#ifndef URVM_CURRENT_H
#define URVM_CURRENT_H

#include "urvm_visibility.h"

enum {
  URVM_ST_WRENCH = 0,              /* X Y Z K M N, body frame at the vehicle CoM */
  URVM_ST_V0 = 6,                  /* constant part of the current, world frame */
  URVM_ST_NRAMP = 9,               /* number of ramps in use */
  URVM_ST_RAMPS = 10,              /* per ramp: Vx Vy Vz start ramp */
  URVM_RAMP_SIZE = 5,
  URVM_MAX_RAMPS = 8,
  URVM_NSTATE = URVM_ST_RAMPS + URVM_RAMP_SIZE * URVM_MAX_RAMPS
};

/* fn(t, out) writes the world-frame [v_f; a_f] at time t and returns 0, or nonzero when it failed
 * (a Python exception, held by the caller) */
typedef int (*urvm_current_fn)(double t, double* out6);

/* A data's current function and its value at the time last asked: evaluated once per forward
 * evaluation (the passive stage invalidates it, the actuation stage of the same evaluation reuses
 * it). After a failure err is set, the function is not called again and zero flow is used until the
 * flag is cleared, so the step is abandoned instead of going on with NaN. */
typedef struct {
  urvm_current_fn fn;
  double t, v[6];
  int valid, err;
} UrvmCurrent;

/* world-frame current (v_f, a_f) at time t from the plugin state st (urvm_mj.hydro.current) */
URVM_HIDDEN
void urvm_current_ramps(const double* st, double t, double v[3], double a[3]);

/* the current of a data: its function c->fn when set (asked once per time), else the ramps of st */
URVM_HIDDEN
void urvm_current_eval(UrvmCurrent* c, const double* st, double t, double v[3], double a[3]);

/* exported for Python: the plugin-state size and the number of ramps it holds */
int urvm_nstate(void);
int urvm_max_ramps(void);

#endif /* URVM_CURRENT_H */
