/* urvm_sensors: the sensors on the Measurement in C, the compiled twin of urvm_mj/control/sensors.py
 * (the readable reference, and the oracle of tests/control/test_sensors.py, bit for bit).
 *
 * The truth and the measurement are flat [eta 6, nu 6, q n, qd n, omega h]; seven channels (position,
 * attitude, linear velocity, angular velocity, joint positions, joint rates, propeller rates), each
 * with per-component white noise, bias and quantisation, a sample period with hold and a latency in
 * controller updates. Configuration: the buffer of Sensors.pack():
 *   [version, n, h, seed low 32 bits, seed high 32 bits, 7 x (period s, latency), N x (sigma, bias, quantum)]
 * The noise is counter based: splitmix64 of (seed, channel, component, sample index) -> two uniforms
 * -> Box-Muller with the C library's log, sqrt and cos, as Python's math module calls them.
 * No global mutable state: one heap block per sensor set.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "urvm_sensors.h"

#define SENSORS_VERSION 1
#define NCH 7
#define MAX_LATENCY 10000

static const uint64_t GOLDEN = 0x9E3779B97F4A7C15ULL;

typedef struct {
  int start, size, latency;
  double period;
  /* state */
  int has_t0, has_held;
  double t0, k;
  uint64_t count;
  int perfect;
} Chan;

typedef struct {
  int n, h, size, perfect;
  uint64_t seed;
  Chan ch[NCH];
  double *sigma, *bias, *quantum;   /* per component */
  uint64_t* key;                     /* per component */
  double* held;                      /* per component */
  double* queue;                     /* per channel: (latency + 1) x size, at qoff[c] */
  int qoff[NCH];
  int has_t;
  double t_last;
  uint64_t calls;
} Sensors;

static uint64_t mix64(uint64_t z) {   /* the splitmix64 finaliser */
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

static double normal(uint64_t key, uint64_t k) {
  uint64_t a = mix64(key + GOLDEN*(2*k + 1)), b = mix64(key + GOLDEN*(2*k + 2));
  double u1 = (double)((a >> 11) + 1) * 0x1p-53, u2 = (double)(b >> 11) * 0x1p-53;
  return sqrt(-2.0*log(u1)) * cos((2.0*3.141592653589793) * u2);
}

void urvm_sensors_reset(void* p) {
  Sensors* s = (Sensors*)p;
  s->has_t = 0; s->t_last = 0.0; s->calls = 0;
  for (int c = 0; c < NCH; c++) {
    s->ch[c].has_t0 = 0; s->ch[c].has_held = 0; s->ch[c].t0 = 0.0; s->ch[c].k = 0.0; s->ch[c].count = 0;
  }
}

void urvm_sensors_free(void* p) {
  Sensors* s = (Sensors*)p;
  if (!s) return;
  free(s->sigma); free(s->bias); free(s->quantum); free(s->key); free(s->held); free(s->queue);
  free(s);
}

void* urvm_sensors_new(const double* buf, int len) {
  if (!buf || len < 5 + 2*NCH || buf[0] != SENSORS_VERSION) return NULL;
  double nd = buf[1], hd = buf[2];
  if (!(nd >= 0 && nd < 65536 && hd >= 0 && hd < 65536) || nd != floor(nd) || hd != floor(hd)) return NULL;
  int n = (int)nd, h = (int)hd, size = 12 + 2*n + h;
  if (len != 5 + 2*NCH + 3*size) return NULL;
  Sensors* s = (Sensors*)calloc(1, sizeof(Sensors));
  if (!s) return NULL;
  s->n = n; s->h = h; s->size = size;
  s->seed = (uint64_t)buf[3] | ((uint64_t)buf[4] << 32);
  s->sigma = (double*)calloc((size_t)size, sizeof(double));
  s->bias = (double*)calloc((size_t)size, sizeof(double));
  s->quantum = (double*)calloc((size_t)size, sizeof(double));
  s->key = (uint64_t*)calloc((size_t)size, sizeof(uint64_t));
  s->held = (double*)calloc((size_t)size, sizeof(double));
  if (!s->sigma || !s->bias || !s->quantum || !s->key || !s->held) { urvm_sensors_free(s); return NULL; }
  const int sizes[NCH] = {3, 3, 3, 3, n, n, h};
  int start = 0, qlen = 0;
  s->perfect = 1;
  for (int c = 0; c < NCH; c++) {
    Chan* ch = &s->ch[c];
    ch->start = start; ch->size = sizes[c];
    ch->period = buf[5 + 2*c];
    double lat = buf[6 + 2*c];
    if (!(ch->period >= 0 && isfinite(ch->period)) || !(lat >= 0 && lat <= MAX_LATENCY) || lat != floor(lat)) {
      urvm_sensors_free(s); return NULL;
    }
    ch->latency = (int)lat;
    ch->perfect = ch->period == 0.0 && ch->latency == 0;
    for (int j = 0; j < ch->size; j++) {
      int i = start + j;
      const double* v = buf + 5 + 2*NCH + 3*i;
      if (!(v[0] >= 0 && isfinite(v[0])) || !isfinite(v[1]) || !(v[2] >= 0 && isfinite(v[2]))) {
        urvm_sensors_free(s); return NULL;
      }
      s->sigma[i] = v[0]; s->bias[i] = v[1]; s->quantum[i] = v[2];
      if (v[0] != 0.0 || v[1] != 0.0 || v[2] != 0.0) ch->perfect = 0;
      /* the key of (seed, channel, component), as sensors.stream_key */
      s->key[i] = mix64(s->seed + GOLDEN*((((uint64_t)c << 20) | (uint64_t)j) + 1));
    }
    s->qoff[c] = qlen;
    if (ch->latency > 0) qlen += (ch->latency + 1)*ch->size;
    if (!ch->perfect) s->perfect = 0;
    start += ch->size;
  }
  if (qlen > 0) {
    s->queue = (double*)calloc((size_t)qlen, sizeof(double));
    if (!s->queue) { urvm_sensors_free(s); return NULL; }
  }
  urvm_sensors_reset(s);
  return s;
}

/* quantise(x + bias + sigma n), each step only where it is non-zero (a zero step keeps x's bits) */
static void sample(const Sensors* s, const Chan* ch, const double* x, double* y) {
  for (int j = 0; j < ch->size; j++) {
    int i = ch->start + j;
    double v = x[i];
    if (s->bias[i] != 0.0) v = v + s->bias[i];
    if (s->sigma[i] != 0.0) v = v + s->sigma[i]*normal(s->key[i], ch->count);
    if (s->quantum[i] != 0.0) v = floor(v/s->quantum[i] + 0.5)*s->quantum[i];
    y[i] = v;
  }
}

/* The mutable state as doubles, for handing a run over between this port and the Python one (the
 * same layout as Sensors._state in sensors.py): [has_t, t_last, calls, 7 x (has_t0, has_held, t0, k,
 * count), held (size), the latency queues (each channel's (latency + 1) x size rows)]. */
static int queue_len(const Sensors* s) {
  int qlen = 0;
  for (int c = 0; c < NCH; c++) if (s->ch[c].latency > 0) qlen += (s->ch[c].latency + 1)*s->ch[c].size;
  return qlen;
}

int urvm_sensors_state_size(const void* p) {
  const Sensors* s = (const Sensors*)p;
  return 3 + 5*NCH + s->size + queue_len(s);
}

void urvm_sensors_get_state(const void* p, double* out) {
  const Sensors* s = (const Sensors*)p;
  out[0] = s->has_t; out[1] = s->t_last; out[2] = (double)s->calls;
  for (int c = 0; c < NCH; c++) {
    const Chan* ch = &s->ch[c];
    double* o = out + 3 + 5*c;
    o[0] = ch->has_t0; o[1] = ch->has_held; o[2] = ch->t0; o[3] = ch->k; o[4] = (double)ch->count;
  }
  memcpy(out + 3 + 5*NCH, s->held, (size_t)s->size*sizeof(double));
  if (s->queue) memcpy(out + 3 + 5*NCH + s->size, s->queue, (size_t)queue_len(s)*sizeof(double));
}

void urvm_sensors_set_state(void* p, const double* in) {
  Sensors* s = (Sensors*)p;
  s->has_t = in[0] != 0.0; s->t_last = in[1]; s->calls = (uint64_t)in[2];
  for (int c = 0; c < NCH; c++) {
    Chan* ch = &s->ch[c];
    const double* v = in + 3 + 5*c;
    ch->has_t0 = v[0] != 0.0; ch->has_held = v[1] != 0.0; ch->t0 = v[2]; ch->k = v[3];
    ch->count = (uint64_t)v[4];
  }
  memcpy(s->held, in + 3 + 5*NCH, (size_t)s->size*sizeof(double));
  if (s->queue) memcpy(s->queue, in + 3 + 5*NCH + s->size, (size_t)queue_len(s)*sizeof(double));
}

int urvm_sensors_last_time(const void* p, double* t) {
  const Sensors* s = (const Sensors*)p;
  *t = s->t_last;
  return s->has_t;
}

int urvm_sensors_apply(void* p, double t, const double* truth, double* measured, int size) {
  Sensors* s = (Sensors*)p;
  if (size != s->size) return 1;
  if (!isfinite(t)) return 3;
  if (s->has_t && t < s->t_last) return 2;
  s->has_t = 1; s->t_last = t;
  if (s->perfect) {
    memcpy(measured, truth, (size_t)size*sizeof(double));
    return 0;
  }
  uint64_t i = s->calls;
  for (int c = 0; c < NCH; c++) {
    Chan* ch = &s->ch[c];
    const size_t bytes = (size_t)ch->size*sizeof(double);
    if (ch->perfect) { memcpy(measured + ch->start, truth + ch->start, bytes); continue; }
    double per = ch->period;
    if (!ch->has_held || per == 0.0 || t >= ch->t0 + ch->k*per - 1e-9*per) {
      if (!ch->has_t0) { ch->has_t0 = 1; ch->t0 = t; }
      sample(s, ch, truth, s->held);
      ch->count++;
      if (per != 0.0) ch->k = floor((t - ch->t0)/per + 1e-9) + 1.0;
      if (!ch->has_held && ch->latency > 0) {   /* the first reading fills the latency queue */
        for (int r = 0; r <= ch->latency; r++)
          memcpy(s->queue + s->qoff[c] + (size_t)r*ch->size, s->held + ch->start, bytes);
      }
      ch->has_held = 1;
    }
    if (ch->latency == 0) { memcpy(measured + ch->start, s->held + ch->start, bytes); continue; }
    uint64_t L1 = (uint64_t)ch->latency + 1;
    double* q = s->queue + s->qoff[c];
    memcpy(q + (size_t)(i % L1)*ch->size, s->held + ch->start, bytes);
    memcpy(measured + ch->start, q + (size_t)((i + 1) % L1)*ch->size, bytes);
  }
  s->calls = i + 1;
  return 0;
}
