/* urvm_dispatch.h: the process-wide callback registry for models whose hydrodynamics run in Python.
 *
 * MuJoCo's mjcb_passive, mjcb_act_dyn and mjcb_act_bias are process-global. urvm_mj installs
 * urvm_cb_passive/act_dyn/act_bias once, permanently (mujoco.set_mjcb_* accept ctypes pointers to C
 * functions and store them as they are: no Python, no GIL). They forward to the Python layer only for
 * the models registered here (Python-backend Plants) and return at once, with what MuJoCo does
 * without a callback, for every other model: native Plants, mujoco.rollout copies, the temporary
 * models of a compilation. */
#ifndef URVM_DISPATCH_H
#define URVM_DISPATCH_H

#include <mujoco/mujoco.h>

enum { URVM_MAX_PY_MODELS = 4096 };
typedef int (*urvm_py_passive_fn)(const mjModel* m, mjData* d);
typedef int (*urvm_py_act_fn)(const mjModel* m, mjData* d, int id, int bias, mjtNum* out);

/* the Python layer's entry points (set once, before any model is registered) */
void urvm_dispatch_set_python(urvm_py_passive_fn passive_fn, urvm_py_act_fn act_fn);
/* route m's callbacks to Python (0), or -1 when URVM_MAX_PY_MODELS models are registered */
int urvm_dispatch_register(const mjModel* m);
/* stop routing m's callbacks to Python; returns the number of models still registered */
int urvm_dispatch_unregister(const mjModel* m);
int urvm_dispatch_registered(const mjModel* m);

/* the callbacks to install in mjcb_passive, mjcb_act_dyn, mjcb_act_bias */
void urvm_cb_passive(const mjModel* m, mjData* d);
mjtNum urvm_cb_act_dyn(const mjModel* m, const mjData* d, int id);
mjtNum urvm_cb_act_bias(const mjModel* m, const mjData* d, int id);

#endif /* URVM_DISPATCH_H */
