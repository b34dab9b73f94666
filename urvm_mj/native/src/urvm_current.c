/* urvm_current: the current of the plugin's inputs (see urvm_current.h). */
#include "urvm_current.h"

#include <string.h>

int urvm_nstate(void) { return URVM_NSTATE; }
int urvm_max_ramps(void) { return URVM_MAX_RAMPS; }

void urvm_current_ramps(const double* st, double t, double v[3], double a[3]) {
  v[0] = st[URVM_ST_V0]; v[1] = st[URVM_ST_V0+1]; v[2] = st[URVM_ST_V0+2];
  a[0] = a[1] = a[2] = 0;
  int nr = (int) st[URVM_ST_NRAMP];
  if (nr > URVM_MAX_RAMPS) nr = URVM_MAX_RAMPS;
  for (int k = 0; k < nr; k++) {
    const double* r = st + URVM_ST_RAMPS + URVM_RAMP_SIZE*k;
    double s, ds;
    if (r[4] == 0) {
      s = t >= r[3] ? 1.0 : 0.0;
      ds = 0.0;
    } else {
      double x = (t - r[3]) / r[4];
      x = x < 0 ? 0 : (x > 1 ? 1 : x);
      s = x*x*(3.0 - 2.0*x);
      ds = 6.0*x*(1.0 - x) / r[4];
    }
    for (int i = 0; i < 3; i++) { v[i] += s*r[i]; a[i] += ds*r[i]; }
  }
}

void urvm_current_eval(UrvmCurrent* c, const double* st, double t, double v[3], double a[3]) {
  if (!c->fn) {
    urvm_current_ramps(st, t, v, a);
    return;
  }
  if (!c->valid || c->t != t) {
    if (c->err || c->fn(t, c->v)) {
      c->err = 1;
      memset(c->v, 0, sizeof(c->v));
    }
    c->t = t;
    c->valid = 1;
  }
  for (int i = 0; i < 3; i++) { v[i] = c->v[i]; a[i] = c->v[3+i]; }
}
