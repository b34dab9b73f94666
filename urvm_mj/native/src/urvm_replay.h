/* urvm_replay.h: the pool-replay loop without Python per step (urvm_mj.loop.replay): a job per
 * trial (the joint servo of urvm_mj/control/servo.py driving the arm to a reference table, an
 * optional linear vehicle drag, guarded plant steps), advanced in chunks on the C thread pool. */
#ifndef URVM_REPLAY_H
#define URVM_REPLAY_H

#include <mujoco/mujoco.h>

#define URVM_REPLAY_ABI 1
#define URVM_REPLAY_MAX_JOINTS 16

enum { URVM_RWHY_OK = 0, URVM_RWHY_DIVERGED = 1, URVM_RWHY_CURRENT = 2, URVM_RWHY_MEMORY = 3,
       URVM_RWHY_PLUGIN = 4, URVM_RWHY_SIZE = 5 };

/* One trial. Python builds its ctypes view from the layout table "replay" (urvm_layout.h). */
typedef struct {
  const mjModel* m;
  double* state;                 /* mj_stateSize(m, mjSTATE_INTEGRATION): the state at index k */
  int n, every;                  /* joints; record every `every` indices */
  const int *q_adr, *v_adr;      /* n each: the arm joints in qpos / qvel */
  const double *kp, *kd, *ki, *tau_max;   /* n each: the servo's gains and limits */
  double dt;                     /* the servo's control period (s) */
  double* s;                     /* n: the servo's integral state (in and out) */
  const double *q_ref, *qd_ref;  /* (n_total + 1) x n: the reference at each step index */
  const double* lin;             /* 6 [X_u Y_v Z_w K_p M_q N_r] or NULL: linear drag at the origin */
  const double* com;             /* 3: the vehicle CoM (body frame), where the plant takes the wrench */
  double* rec;                   /* rec_cap rows [t, qpos nq, qvel nv, tau n] */
  int rec_cap, nrec;
  long long k, n_total;          /* next step index; the last index (recorded, not stepped) */
  int why;                       /* URVM_RWHY_*; k is then the index whose step failed (undone) */
} UrvmReplay;

int urvm_replay_abi(void);
int urvm_replay_struct_size(void);

/* Advances job J on data d from index J->k up to (not including) k_end (and at most to n_total, the
 * last index, which is recorded and not stepped). Returns URVM_RWHY_OK or the failure (also J->why). */
int urvm_replay_run(UrvmReplay* J, mjData* d, long long k_end);

/* Every job advanced by nstep indices, split over `threads` threads of the pool (chunk 0 on the
 * calling thread); datas: `threads` mjData of the jobs' model (one per chunk; a job's result does
 * not depend on which). whys[i]: job i's result. Returns how many failed, or -1 (nothing run) for
 * threads < 1 or nstep < 1. */
int urvm_replay_run_batch(UrvmReplay** jobs, mjData** datas, int count, long long nstep, int* whys,
                          int threads);

#endif /* URVM_REPLAY_H */
