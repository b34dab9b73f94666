/* urvm_state.h: Fossen's state from MuJoCo's free joint and the body-frame pose error, the compiled
 * twins of urvm_mj.state.free_joint_to_fossen, unit_quaternion and pose_errors_body (same
 * operations in the same order, so the bits agree). eta = [x y z phi theta psi], nu = [u v w p q r]. */
#ifndef URVM_STATE_H
#define URVM_STATE_H

#include "urvm_visibility.h"

/* eta, nu of one free joint (qpos 7, qvel 6); quat (or NULL): the unit quaternion [w x y z] on the way
 * (urvm_mj.state.unit_quaternion's bits) */
void urvm_fossen(const double* qpos, const double* qvel, double eta[6], double nu[6], double* quat);

/* e = [R(Theta)^T (p - p_d), wrap(Theta - Theta_d)] (eq 6.12; urvm_mj.state.pose_errors_body); R: the
 * caller's euler_to_rotation of eta (saves its six trigonometric calls), or NULL */
URVM_HIDDEN
void urvm_pose_error(double e[6], const double eta[6], const double eta_d[6], const double* R);

#endif /* URVM_STATE_H */
