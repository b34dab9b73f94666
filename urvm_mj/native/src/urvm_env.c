/* The station-keeping tasks' observation and reward (urvm_mj.env.tasks.StationKeeping) from a raw
 * state, for the single envs and for every copy of a batched env inside its thread's share of the
 * compiled batch (urvm_loop_run_batch), so that observing costs no Python per copy.
 *
 * The Python formulas of tasks.py are the reference (and the path without the native library); this
 * is the same arithmetic in the same order (free_joint_to_fossen, station_keeper.pose_errors_body, _errors,
 * _tolerance), with libm's atan2/hypot/sin/cos/acos/exp, which differ from numpy's SIMD loops in the
 * last bit for some arguments: tests/env/test_observe.py bounds the difference. Every env path of a
 * built install observes through here, so a batch, a single env and the Python loop agree bit for bit.
 *
 * Row layout (URVM_OBS_WIDTH in urvm_env.h): position 3, orientation 4, euler 3,
 * body_velocity 6, joint_positions n, joint_velocities n, propeller_rates h, pose_error 6,
 * pilot_torque n, reward 1. */
#include <math.h>

#include "urvm_env.h"
#include "urvm_layout.h"
#include "urvm_math.h"
#include "urvm_state.h"

/* dm_control's gaussian tolerance on (0, upper) as tasks._tolerance computes it for one float */
static double tolerance(double x, double upper, double margin, double scale) {
  if (0.0 <= x && x <= upper) return 1.0;
  double d = ((x < 0.0) ? (0.0 - x) : (x - upper)) / margin * scale;
  return exp(-0.5*(d*d));
}

int urvm_env_obs_abi(void) { return 1; }

/* the layout tables of StationObs and of the observation row (urvm_layout.h) */
#define OF(f, t) URVM_SFIELD(StationObs, f, t)
static const UrvmLayoutField station_obs_fields[] = {
  OF(qpos, URVM_LT_PTR), OF(qvel, URVM_LT_PTR), OF(act, URVM_LT_PTR), OF(free_base, URVM_LT_INT),
  OF(q_adr, URVM_LT_PTR), OF(v_adr, URVM_LT_PTR), OF(act_adr, URVM_LT_PTR), OF(n, URVM_LT_INT),
  OF(h, URVM_LT_INT), OF(ref, URVM_LT_PTR), OF(tau, URVM_LT_PTR), OF(params, URVM_LT_PTR),
};
#undef OF
const UrvmLayout urvm_layout_station_obs = URVM_STRUCT_LAYOUT("station_obs", StationObs, station_obs_fields);
static const UrvmLayoutField obs_row_fields[] = {
  URVM_DFIELD("position", 0, 3), URVM_DFIELD("orientation", 3, 4), URVM_DFIELD("euler", 7, 3),
  URVM_DFIELD("body_velocity", 10, 6), URVM_DFIELD_NH("joint_positions", 16, 0, 0, 0, 1, 0),
  URVM_DFIELD_NH("joint_velocities", 16, 1, 0, 0, 1, 0), URVM_DFIELD_NH("propeller_rates", 16, 2, 0, 0, 0, 1),
  URVM_DFIELD_NH("pose_error", 16, 2, 1, 6, 0, 0), URVM_DFIELD_NH("pilot_torque", 22, 2, 1, 0, 1, 0),
  URVM_DFIELD_NH("reward", 22, 3, 1, 1, 0, 0),
};
const UrvmLayout urvm_layout_obs_row = URVM_ROW_LAYOUT("obs_row", 23, 3, 1, obs_row_fields);

int urvm_env_observe(const StationObs* a, double* out) {
  return urvm_env_station_obs(a->qpos, a->qvel, a->act, a->free_base, a->q_adr, a->v_adr, a->act_adr, a->n,
                              a->h, a->ref, a->tau, a->params, out);
}

int urvm_env_obs_struct_size(void) { return (int)sizeof(StationObs); }

/* ref: eta0 (6) then quat0 (4) of the episode; params: position tolerance, position margin, attitude
 * tolerance, attitude margin, the gaussian scale (tasks.py's constants). Returns the row's length. */
int urvm_env_station_obs(const double* qpos, const double* qvel, const double* act, int free_base,
                         const int* q_adr, const int* v_adr, const int* act_adr, int n, int h,
                         const double* ref, const double* tau, const double* params, double* out) {
  double eta[6] = {0}, nu[6] = {0}, quat[4] = {1.0, 0.0, 0.0, 0.0};
  if (free_base) urvm_fossen(qpos, qvel, eta, nu, quat);
  double* o = out;
  for (int i = 0; i < 3; i++) *o++ = eta[i];
  for (int i = 0; i < 4; i++) *o++ = quat[i];
  for (int i = 3; i < 6; i++) *o++ = eta[i];
  for (int i = 0; i < 6; i++) *o++ = nu[i];
  for (int j = 0; j < n; j++) *o++ = qpos[q_adr[j]];
  for (int j = 0; j < n; j++) *o++ = qvel[v_adr[j]];
  for (int j = 0; j < h; j++) *o++ = act[act_adr[j]];
  /* pose_errors_body(eta, eta0) */
  const double* e0 = ref;
  urvm_pose_error(o, eta, e0, NULL);
  o += 6;
  for (int j = 0; j < n; j++) *o++ = tau[j];
  /* StationKeeping._errors and the gaussian tolerance of its reward */
  const double* q0 = ref + 6;
  double dx = eta[0] - e0[0], dy = eta[1] - e0[1], dz = eta[2] - e0[2];
  double dp = sqrt(dx*dx + dy*dy + dz*dz);
  double dq = fabs(quat[0]*q0[0] + quat[1]*q0[1] + quat[2]*q0[2] + quat[3]*q0[3]);
  double da = 2.0*acos(dq < 1.0 ? dq : 1.0);
  *o++ = tolerance(dp, params[0], params[1], params[4])*tolerance(da, params[2], params[3], params[4]);
  return (int)(o - out);
}
