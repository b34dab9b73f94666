/* urvm_step.h: guarded stepping of a model with the urvm.hydro plugin. A step whose qacc warning
 * fires, whose state is not finite or beyond URVM_STATE_BOUND, or whose current function failed is
 * undone (the state before it restored), so a caller never goes on from a diverged state. */
#ifndef URVM_STEP_H
#define URVM_STEP_H

#include "urvm_visibility.h"

#include <mujoco/mujoco.h>

/* A state entry (qpos, qvel, act) beyond this magnitude counts as diverged: a finite 1e124 is no
 * more a simulation than a NaN (urvm_mj.plant.plant.STATE_BOUND, the same bound in Python). */
#define URVM_STATE_BOUND 1e10
double urvm_state_bound(void);

/* the scratch urvm_step_guarded needs for m: 1 + nq + 2 nv + na doubles */
URVM_HIDDEN
int urvm_step_scratch_size(const mjModel* m);

/* One guarded mj_step: 1 if good; 0 if it failed (*why = 1 diverged, 2 the current function
 * failed), the state before it restored (time, qpos, qvel, act, qacc_warmstart; the plugin state is
 * not changed by a step). last: urvm_step_scratch_size(m) doubles. inst: urvm_instance(m). */
URVM_HIDDEN
int urvm_step_guarded(const mjModel* m, mjData* d, int inst, mjtNum* last, int* why);

/* n guarded steps without leaving C: the number of good steps (n and *why = 0 if none failed; -1: out
 * of memory). For Plant.step: the Python loop costs more than the step. */
int urvm_step_n(const mjModel* m, mjData* d, int n, int* why);

#endif /* URVM_STEP_H */
