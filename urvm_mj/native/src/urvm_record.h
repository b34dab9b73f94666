/* urvm_record.h: the recorded series of a run evaluated at compiled speed (urvm_mj/loop/series.py):
 * per recorded sample the plant's forward evaluation and the rows of records.record that need it
 * (end-effector position, thrusts, the coupling wrench of Plant.coupling_wrench, eq 3.46-3.49). */
#ifndef URVM_RECORD_H
#define URVM_RECORD_H

#include <mujoco/mujoco.h>

#define URVM_RECORD_ABI 4
enum { URVM_RECORD_ADDED_MASS = 1, URVM_RECORD_BUOYANCY = 4 };   /* flags: the force model's terms */

int urvm_record_abi(void);
/* the wet-body row (layout table "record_row", urvm_layout.h): its size in doubles, and field i's
 * name, offset and size (NULL past the last) */
int urvm_record_row_size(void);
const char* urvm_record_field(int i, int* offset, int* size);

/* Evaluate the nrec samples (rows of `state`: t, qpos, qvel, act; rows of `input`: tau nj, volts nthr;
 * rows of `flow`: the current's world v_f, a_f at t) and write ee (nrec x 3, when ee_site >= 0), thrust
 * (nrec x nthr) and coupling (nrec x 6). arm: the narm arm bodies, inertia their 6x6 rigid inertias
 * (Plant's), wet the index of each one's row in `rows` or -1; pm: the drag probe (NULL: no arm
 * drag; its laws are read from it, its data never stepped) and probe_of each arm body's free body in it or -1. Returns 0; 1 + i when sample i's
 * evaluation is not finite or MuJoCo flagged it (the caller re-evaluates it to raise the Plant's
 * error); -1 out of memory. Reads the model, writes only the data it evaluates (left at the last
 * sample) and the outputs. */
int urvm_record_eval(const mjModel* m, mjData* d, int nrec, const mjtNum* state, const mjtNum* input,
                     const mjtNum* flow, int nj, const int* dof_adr, int nthr, const int* thr_act,
                     int vehicle, int narm, const int* arm, const mjtNum* inertia, const int* wet,
                     const mjtNum* rows, int flags, const mjModel* pm, const int* probe_of,
                     int ee_site, mjtNum* ee, mjtNum* thrust, mjtNum* coupling);

#endif /* URVM_RECORD_H */
