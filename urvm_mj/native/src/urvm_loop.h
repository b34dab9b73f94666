/* urvm_loop.h: the compiled closed loop (urvm_loop.c): the run's record, UrvmLoop, and its calls.
 * Python builds its ctypes view of UrvmLoop from the layout table "loop" (urvm_layout.h), never from
 * a copy of this order. */
#ifndef URVM_LOOP_H
#define URVM_LOOP_H

#include <mujoco/mujoco.h>

enum { PILOT_ZERO = 0, PILOT_TABLE = 1, PILOT_PIECEWISE = 2, PILOT_SINUSOID = 3 };
enum { VOLT_HELD = 0, VOLT_KEEPER = 1, VOLT_WRENCH = 2, VOLT_THRUST = 3 };
enum { WHY_OK = 0, WHY_DIVERGED = 1, WHY_CURRENT = 2, WHY_CONTROLLER = 3, WHY_VOLTAGE = 4, WHY_MEMORY = 5,
       WHY_SENSORS = 6, WHY_MEASUREMENT = 7 };

/* The sensors' hook (urvm_sensors_apply): measured = sense(sensors, t, truth); nonzero on failure. */
typedef int (*urvm_sense_fn)(void* sensors, double t, const double* truth, double* measured, int size);

typedef struct {
#ifdef URVM_LAYOUT_SWAP_TEST     /* the layout test's private build: two same-size fields swapped */
  mjData* d;
  const mjModel* m;
#else
  const mjModel* m;
  mjData* d;
#endif
  int n, h, free_base, record_every;
  const int *q_adr, *v_adr, *thr_act, *thr_adr;
  /* pilot: table rows of n per step index; piecewise [nb, breaks nb, taus (nb + 1) x n]; sinusoid
   * [amplitude n, frequency n, phase n, offset n] */
  int pilot_kind, pilot_rows;
  const double* pilot;
  /* voltages: held `volts`; the keeper `ctl`; or ctl's driver on `cmd` (6 or h) every `hold` steps */
  int volt_kind, hold, with_u0, current_known;
  void* ctl;
  const double* cmd;
  double* volts;                 /* h: in the held / last voltages, out the last ones */
  /* sensors (optional): measured = sense(sensors, t, truth) at the keeper's updates */
  urvm_sense_fn sense;
  void* sensors;
  /* records (record_every > 0): rec_state rows [t, qpos, qvel, act], rec_input rows [tau n, volts h],
   * rec_diag rows of ndiag (keeper), at most rec_cap rows */
  double *rec_state, *rec_input, *rec_diag;
  int ndiag, rec_cap, nrec;
  double* tv;                    /* 6, accumulated |wrench_cmd change| over the updates (keeper) */
  double* last_wrench;           /* 6 */
  int has_last_wrench;
  /* progress */
#ifdef URVM_LAYOUT_SWAP_TEST
  long long n_total, k;
#else
  long long k, n_total;          /* next step index; the index of the last sample (no step after it) */
#endif
  int why, code;                 /* the failure (WHY_*) and the controller's code */
  double* work;                  /* 1 + nq + 2 nv + na + 2 (input size + 12 + 2 n + h) doubles, caller's */
  double* tau_out;               /* n or NULL: the pilot's torques where the run stopped (the failed
                                  * index after a failure) */
  int forward_after;             /* 1: mj_forward at the final state after a good run (dm_control's
                                  * legacy_step: every derived quantity belongs to the new state) */
} UrvmLoop;

int urvm_loop_abi(void);
int urvm_loop_struct_size(void);
/* Steps the loop from index L->k up to (not including) k_end (urvm_loop.c). */
int urvm_loop_run(UrvmLoop* L, long long k_end, int wrench_offset);
int urvm_loop_run_batch(UrvmLoop** loops, int count, long long nstep, int* whys, int threads,
                        const double* in, int in_width, double* obs, int obs_width, const double* refs,
                        const double* params);

#endif /* URVM_LOOP_H */
