/* urvm_plugin.h: urvm.hydro, the urvm-mj hydrodynamic layer and Healey thrusters as a MuJoCo engine
 * plugin (passive and actuator capabilities), laid out as MuJoCo's own plugins are: the
 * configuration parsed once per mjData in init (urvm_parse.h), compute, and a registration at
 * library load (mjPLUGIN_LIB_INIT). The C twin of urvm_mj/plant/forces.py (the readable reference
 * and the test oracle).
 *
 * This header: what the rest of the library and Python call on a model or data that carries the
 * plugin. */
#ifndef URVM_PLUGIN_H
#define URVM_PLUGIN_H

#include "urvm_visibility.h"

#include <mujoco/mujoco.h>

#include "urvm_current.h"

/* header version this library was compiled against (compare with mj_version()) */
int urvm_mujoco_version(void);

/* index of this plugin's instance in a compiled model, -1 if none */
int urvm_instance(const mjModel* m);

/* Set (fn != NULL) or clear a current function on one mjData (see urvm_current.h): it overrides the
 * plugin-state current of that data only (not copied by mj_copyData); for arbitrary Python current
 * callables. Returns 0, -1 if no plugin. */
int urvm_set_current_fn(mjData* d, int instance, urvm_current_fn fn);

/* Whether the current function of this data failed since the flag was last cleared (1/0; -1 if no
 * plugin); clear != 0 clears it. For callers of mj_forward / mj_step outside urvm_step_n. */
int urvm_current_error(mjData* d, int instance, int clear);

/* The world-frame current [v_f a_f] this data's plugin applies at time t (out: 6). 0; 1 if the data's
 * current function failed (out zero, the failure flagged as in a step); -1 without the plugin. */
int urvm_current_at(const mjModel* m, mjData* d, double t, double* out);

/* After a step that is undone: forget the added-mass guard (M is no longer what the plugin last
 * wrote) and the current cache and its failure flag. No-op without the plugin's data. */
URVM_HIDDEN
void urvm_plugin_forget(mjData* d, int instance);

#endif /* URVM_PLUGIN_H */
