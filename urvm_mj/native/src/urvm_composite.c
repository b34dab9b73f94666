/* urvm_composite: the added-mass inertia in MuJoCo's com-based coordinates and the dense LDL of M
 * (see urvm_composite.h). */
#include "urvm_composite.h"

#include <string.h>

#include "urvm_math.h"

/* index of entry (i, j) of a packed symmetric 3x3 */
URVM_ALWAYS_INLINE int sym3(int i, int j) { return i >= j ? i*(i + 1)/2 + j : j*(j + 1)/2 + i; }

void urvm_composite_inertia(mjtNum P[URVM_PK], const mjtNum R[9], const mjtNum r[3], const mjtNum MA[36],
                            int diag) {
  mjtNum* restrict W = P + URVM_PK_W;
  mjtNum* restrict Q = P + URVM_PK_Q;
  mjtNum* restrict S = P + URVM_PK_S;
  P[21] = P[22] = P[23] = 0;
  if (diag) {
    /* M_A = diag(Dl, Da): Q = R Dl R^T, W = R Da R^T + S [r]x^T, S = [r]x Q (row i of S [r]x^T
     * is r x row i of S); written out, lower triangles only */
    const mjtNum l0 = MA[0], l1 = MA[7], l2 = MA[14], a0 = MA[21], a1 = MA[28], a2 = MA[35];
    const mjtNum R0 = R[0], R1 = R[1], R2 = R[2], R3 = R[3], R4 = R[4], R5 = R[5];
    const mjtNum R6 = R[6], R7 = R[7], R8 = R[8];
    const mjtNum x0 = l0*R0, x1 = l1*R1, x2 = l2*R2, x3 = l0*R3, x4 = l1*R4, x5 = l2*R5;
    const mjtNum x6 = l0*R6, x7 = l1*R7, x8 = l2*R8;
    const mjtNum y0 = a0*R0, y1 = a1*R1, y2 = a2*R2, y3 = a0*R3, y4 = a1*R4, y5 = a2*R5;
    const mjtNum y6 = a0*R6, y7 = a1*R7, y8 = a2*R8;
    const mjtNum q00 = x0*R0 + x1*R1 + x2*R2, q10 = x3*R0 + x4*R1 + x5*R2, q11 = x3*R3 + x4*R4 + x5*R5;
    const mjtNum q20 = x6*R0 + x7*R1 + x8*R2, q21 = x6*R3 + x7*R4 + x8*R5, q22 = x6*R6 + x7*R7 + x8*R8;
    const mjtNum r0 = r[0], r1 = r[1], r2 = r[2];
    /* S = [r]x Q, Q symmetric: column j of Q is (q0j, q1j, q2j) */
    const mjtNum s00 = r1*q20 - r2*q10, s01 = r1*q21 - r2*q11, s02 = r1*q22 - r2*q21;
    const mjtNum s10 = r2*q00 - r0*q20, s11 = r2*q10 - r0*q21, s12 = r2*q20 - r0*q22;
    const mjtNum s20 = r0*q10 - r1*q00, s21 = r0*q11 - r1*q10, s22 = r0*q21 - r1*q20;
    Q[0] = q00; Q[1] = q10; Q[2] = q11; Q[3] = q20; Q[4] = q21; Q[5] = q22;
    S[0] = s00; S[1] = s01; S[2] = s02;
    S[3] = s10; S[4] = s11; S[5] = s12;
    S[6] = s20; S[7] = s21; S[8] = s22;
    /* (S [r]x^T)_ij = (r x S_i)_j */
    W[0] = y0*R0 + y1*R1 + y2*R2 + (r1*s02 - r2*s01);
    W[1] = y3*R0 + y4*R1 + y5*R2 + (r1*s12 - r2*s11);
    W[2] = y3*R3 + y4*R4 + y5*R5 + (r2*s10 - r0*s12);
    W[3] = y6*R0 + y7*R1 + y8*R2 + (r1*s22 - r2*s21);
    W[4] = y6*R3 + y7*R4 + y8*R5 + (r2*s20 - r0*s22);
    W[5] = y6*R6 + y7*R7 + y8*R8 + (r0*s21 - r1*s20);
    return;
  }
  mjtNum X[36] = {0}, Y[36], I[36];
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) {
      mjtNum Rt = R[3*j+i];                         /* (R^T)_ij */
      X[6*i + 3 + j] = Rt;                          /* nu_lin <- v */
      X[6*(3+i) + j] = Rt;                          /* nu_ang <- w */
    }
    /* nu_lin <- w: row i of -R^T [r]x, with a = row i of R^T: -a^T [r]x = (r x a)^T */
    const mjtNum a[3] = {R[i], R[3+i], R[6+i]};
    mjtNum row[3];
    cross3(row, r, a);
    for (int j = 0; j < 3; j++) X[6*i + j] = row[j];
  }
  for (int i = 0; i < 6; i++) for (int j = 0; j < 6; j++) {
    mjtNum s = 0;
    for (int k = 0; k < 6; k++) s += MA[6*i + k]*X[6*k + j];
    Y[6*i + j] = s;
  }
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j <= i; j++) {
      mjtNum s = 0;
      for (int k = 0; k < 6; k++) s += X[6*k + i]*Y[6*k + j];
      I[6*i + j] = I[6*j + i] = s;
    }
  }
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j <= i; j++) {
      W[sym3(i, j)] = I[6*i + j];
      Q[sym3(i, j)] = I[6*(3+i) + 3 + j];
    }
    for (int j = 0; j < 3; j++) S[3*i+j] = I[6*i + 3 + j];
  }
}

/* MuJoCo's reverse L^T D L elimination (mj_factorI) of a dense lower triangle stored by rows, in
 * place; 0, or -1 at a pivot below mjMINVAL. Inlined with a constant nv, the compiler unrolls it. */
URVM_ALWAYS_INLINE int ldl_dense(mjtNum* restrict L, mjtNum* restrict dinv, int nv) {
#pragma GCC unroll 16
  for (int k = nv - 1; k >= 0; k--) {
    mjtNum* Lk = L + k*(k + 1)/2;
    if (!(Lk[k] >= mjMINVAL)) return -1;
    mjtNum invD = 1 / Lk[k];
    dinv[k] = invD;
#pragma GCC unroll 16
    for (int i = k - 1; i >= 0; i--) {
      mjtNum scl = -Lk[i]*invD, *Li = L + i*(i + 1)/2;
#pragma GCC unroll 16
      for (int c = 0; c <= i; c++) Li[c] += Lk[c]*scl;
    }
    for (int c = 0; c < k; c++) Lk[c] *= invD;
  }
  return 0;
}

/* mj_factorM when M is a dense lower triangle of a small model (a free vehicle with a serial arm
 * of up to 6 joints): the same operations in the same order as MuJoCo, so the same bits, without
 * the sparse bookkeeping. Returns -1 (mj_factorM then does it, with its clamp and warning) for
 * other sizes, sleeping islands, or a pivot below mjMINVAL. */
int urvm_factor_dense(const mjModel* m, mjData* d) {
  if (m->opt.enableflags & mjENBL_SLEEP) return -1;
  int nv = m->nv;
  if (nv < 6 || nv > 12) return -1;
  memcpy(d->qLD, d->M, m->nC*sizeof(mjtNum));
  switch (nv) {
    case 6: return ldl_dense(d->qLD, d->qLDiagInv, 6);
    case 7: return ldl_dense(d->qLD, d->qLDiagInv, 7);
    case 8: return ldl_dense(d->qLD, d->qLDiagInv, 8);
    case 9: return ldl_dense(d->qLD, d->qLDiagInv, 9);
    case 10: return ldl_dense(d->qLD, d->qLDiagInv, 10);
    case 11: return ldl_dense(d->qLD, d->qLDiagInv, 11);
    default: return ldl_dense(d->qLD, d->qLDiagInv, 12);
  }
}

