/* urvm_env.h: the station-keeping tasks' observation row and reward in C (urvm_env.c). */
#ifndef URVM_ENV_H
#define URVM_ENV_H

#define OBS_REF 10       /* a reference row: eta0 (6), quat0 (4) */

/* The observation row's length: position 3, orientation 4, euler 3, body_velocity 6,
 * joint_positions n, joint_velocities n, propeller_rates h, pose_error 6, pilot_torque n, reward 1 */
#define URVM_OBS_WIDTH(n, h) (23 + 3*(n) + (h))

/* One plant's observation arguments (urvm_mj.env.observe builds its ctypes view from the layout table
 * "station_obs"): a single env observes with one pointer, not thirteen converted arguments. */
typedef struct {
  const double *qpos, *qvel, *act;
  int free_base;
  const int *q_adr, *v_adr, *act_adr;
  int n, h;
  const double *ref, *tau, *params;
} StationObs;

int urvm_env_obs_abi(void);
int urvm_env_obs_struct_size(void);
/* ref: eta0 (6) then quat0 (4) of the episode; params: position tolerance, position margin, attitude
 * tolerance, attitude margin, the gaussian scale (tasks.py's constants). Returns the row's length. */
int urvm_env_station_obs(const double* qpos, const double* qvel, const double* act, int free_base,
                         const int* q_adr, const int* v_adr, const int* act_adr, int n, int h,
                         const double* ref, const double* tau, const double* params, double* out);
int urvm_env_observe(const StationObs* a, double* out);

#endif /* URVM_ENV_H */
