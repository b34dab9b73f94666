/* urvm_state: Fossen's state from MuJoCo's free joint and the body-frame pose error (urvm_state.h). */
#include <math.h>

#include "urvm_math.h"
#include "urvm_state.h"

/* urvm_mj.state.free_joint_to_fossen for one state, operation for operation */
void urvm_fossen(const double* qpos, const double* qvel, double eta[6], double nu[6], double* quat) {
  double w = qpos[3], x = qpos[4], y = qpos[5], z = qpos[6];
  double v0 = qvel[0], v1 = qvel[1], v2 = qvel[2];
  double nrm = sqrt(w*w + x*x + y*y + z*z);
  w = w/nrm; x = x/nrm; y = y/nrm; z = z/nrm;
  if (quat) { quat[0] = w; quat[1] = x; quat[2] = y; quat[3] = z; }
  double R00 = 1 - 2*(y*y + z*z), R01 = 2*(x*y - z*w), R02 = 2*(x*z + y*w);
  double R10 = 2*(x*y + z*w), R11 = 1 - 2*(x*x + z*z), R12 = 2*(y*z - x*w);
  double R20 = 2*(x*z - y*w), R21 = 2*(y*z + x*w), R22 = 1 - 2*(x*x + y*y);
  nu[0] = R00*v0 + R10*v1 + R20*v2;
  nu[1] = R01*v0 + R11*v1 + R21*v2;
  nu[2] = R02*v0 + R12*v1 + R22*v2;
  nu[3] = qvel[3]; nu[4] = qvel[4]; nu[5] = qvel[5];
  double c = hypot(R00, R10);
  double theta = atan2(-R20, c);
  double psi = c < 1e-15 ? 0.0 : atan2(R10, R00);      /* urvm_mj.state.GIMBAL_LOCK */
  double sp = sin(psi), cp = cos(psi);
  double phi = atan2(sp*R02 - cp*R12, cp*R11 - sp*R01);
  eta[0] = qpos[0]; eta[1] = qpos[1]; eta[2] = qpos[2];
  eta[3] = phi; eta[4] = theta; eta[5] = psi;
}

void urvm_pose_error(double e[6], const double eta[6], const double eta_d[6], const double* R) {
  double Rown[9], dp[3];
  if (!R) {
    euler_to_rotation(Rown, eta + 3);
    R = Rown;
  }
  for (int j = 0; j < 3; j++) dp[j] = eta[j] - eta_d[j];
  mat3T_vec(e, R, dp);
  for (int j = 0; j < 3; j++) e[3 + j] = wrap_angle(eta[3 + j] - eta_d[3 + j]);
}
