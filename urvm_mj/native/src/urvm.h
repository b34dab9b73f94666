/* urvm.h: the public C API of urvm-mj's library (_urvm_hydro*.so): everything the Python package binds
 * (urvm_mj/native, urvm_mj/control, urvm_mj/loop, urvm_mj/env through ctypes) and a C program may call.
 * The library also registers the MuJoCo engine plugin "urvm.hydro" when it is loaded
 * (mj_loadPluginLibrary). Every function of the library that is not static and not URVM_HIDDEN is
 * declared in one of these headers (tests/native/test_c_units.py checks it).
 *
 * Units, by law rather than by caller (docs/native.md "The C library"):
 *   the plant     urvm_parse (annotations -> configuration), urvm_current (currents, plugin state),
 *                 urvm_plugin (the MuJoCo plugin), urvm_step (guarded stepping), urvm_dispatch
 *                 (MuJoCo's global callbacks for Python-backend models); the force laws in urvm_laws
 *   the model     urvm_model (the controllers' articulated-body model), urvm_state (Fossen state)
 *   control       urvm_control (station keeper), urvm_centralized (App. F), urvm_sensors
 *   runs          urvm_loop (closed loop), urvm_replay (pool replay), urvm_record (recorded series),
 *                 urvm_env (observation and reward), urvm_pool (the worker pool)
 *   layouts       urvm_layout (the tables Python builds its views of the records from) */
#ifndef URVM_H
#define URVM_H

#include "urvm_parse.h"
#include "urvm_current.h"
#include "urvm_plugin.h"
#include "urvm_step.h"
#include "urvm_dispatch.h"
#include "urvm_laws.h"
#include "urvm_state.h"
#include "urvm_control.h"
#include "urvm_centralized.h"
#include "urvm_sensors.h"
#include "urvm_loop.h"
#include "urvm_replay.h"
#include "urvm_record.h"
#include "urvm_env.h"
#include "urvm_pool.h"
#include "urvm_layout.h"

#endif /* URVM_H */
