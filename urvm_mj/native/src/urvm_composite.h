/* urvm_composite.h: the plugin's sums over bodies, evaluated the way MuJoCo's composite-rigid-body
 * algorithm builds M: each body's wrench and added-mass inertia taken to world-frame spatial
 * (com-based, [angular; linear] at c = the subtree com) coordinates, summed up the tree and
 * projected on the dofs' cdof; and MuJoCo's LDL factorisation of a small dense M.
 *
 * A symmetric com-based spatial inertia [[W, S], [S^T, Q]] is packed: W and Q as lower triangles
 * (00 10 11 20 21 22), S by rows, zero padding to URVM_PK (subtree sums are then plain vector adds
 * of URVM_PK numbers). */
#ifndef URVM_COMPOSITE_H
#define URVM_COMPOSITE_H

#include "urvm_visibility.h"

#include <mujoco/mujoco.h>

#include "urvm_math.h"

#if defined(__GNUC__) || defined(__clang__)
#define URVM_ALWAYS_INLINE static inline __attribute__((always_inline))
#else
#define URVM_ALWAYS_INLINE static inline
#endif

enum { URVM_PK_W = 0, URVM_PK_Q = 6, URVM_PK_S = 12, URVM_PK = 24 };

/* P = X^T M_A X packed: a body's added mass (body frame at its origin) as a com-based spatial
 * inertia, X the map from com-based spatial velocity to the body-frame nu: nu_lin = R^T (v - r x w),
 * nu_ang = R^T w, with R the body's rotation and r = origin - c */
URVM_HIDDEN
void urvm_composite_inertia(mjtNum P[URVM_PK], const mjtNum R[9], const mjtNum r[3], const mjtNum MA[36],
                            int diag);

/* mj_factorM for a dense lower-triangle M of 6..12 dofs, the same operations in the same order as
 * MuJoCo (so the same bits) without the sparse bookkeeping. 0, or -1 (the caller then calls
 * mj_factorM, with its clamp and warning) for other sizes, sleeping islands or a pivot below
 * mjMINVAL. */
URVM_HIDDEN
int urvm_factor_dense(const mjModel* m, mjData* d);

/* a body-frame wrench f = [force; moment at the origin] as a world spatial force [torque; force]
 * at c (r = origin - c), added to Fc */
static inline void urvm_add_wrench(mjtNum Fc[6], const mjtNum R[9], const mjtNum r[3], const mjtNum f[6]) {
  mjtNum F[3], T[3], rF[3];
  for (int i = 0; i < 3; i++) {
    F[i] = R[3*i]*f[0] + R[3*i+1]*f[1] + R[3*i+2]*f[2];
    T[i] = R[3*i]*f[3] + R[3*i+1]*f[4] + R[3*i+2]*f[5];
  }
  cross3(rF, r, F);
  for (int i = 0; i < 3; i++) { Fc[i] += T[i] + rF[i]; Fc[3+i] += F[i]; }
}

/* F = P v for a packed spatial inertia P */
URVM_ALWAYS_INLINE void urvm_packed_vec(mjtNum F[6], const mjtNum* restrict P, const mjtNum* restrict v) {
  const mjtNum *W = P + URVM_PK_W, *Q = P + URVM_PK_Q, *S = P + URVM_PK_S;
  F[0] = W[0]*v[0] + W[1]*v[1] + W[3]*v[2] + S[0]*v[3] + S[1]*v[4] + S[2]*v[5];
  F[1] = W[1]*v[0] + W[2]*v[1] + W[4]*v[2] + S[3]*v[3] + S[4]*v[4] + S[5]*v[5];
  F[2] = W[3]*v[0] + W[4]*v[1] + W[5]*v[2] + S[6]*v[3] + S[7]*v[4] + S[8]*v[5];
  F[3] = S[0]*v[0] + S[3]*v[1] + S[6]*v[2] + Q[0]*v[3] + Q[1]*v[4] + Q[3]*v[5];
  F[4] = S[1]*v[0] + S[4]*v[1] + S[7]*v[2] + Q[1]*v[3] + Q[2]*v[4] + Q[4]*v[5];
  F[5] = S[2]*v[0] + S[5]*v[1] + S[8]*v[2] + Q[3]*v[3] + Q[4]*v[4] + Q[5]*v[5];
}

/* F = P [0; e_k]: column 3 + k of a packed spatial inertia */
URVM_ALWAYS_INLINE void urvm_packed_col(mjtNum F[6], const mjtNum* restrict P, int k) {
  static const int col[3][3] = {{0, 1, 3}, {1, 2, 4}, {3, 4, 5}};   /* packed index of (i, k) */
  const mjtNum *Q = P + URVM_PK_Q, *S = P + URVM_PK_S;
  F[0] = S[k]; F[1] = S[3 + k]; F[2] = S[6 + k];
  F[3] = Q[col[k][0]]; F[4] = Q[col[k][1]]; F[5] = Q[col[k][2]];
}

#endif /* URVM_COMPOSITE_H */
