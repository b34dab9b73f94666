/* A small persistent thread pool for the batched loops (urvm_loop_run_batch): `count` chunks, chunk 0
 * on the calling thread, chunk c on worker c - 1. Why not Python threads: a ThreadPoolExecutor costs
 * ~130 us per dispatch here (waking a sleeping thread, then the GIL handoffs to start it and to
 * collect its result), a tenth of a batched env step of 8 copies; these workers run no Python and
 * wait for the next chunk spinning for POOL_SPIN_NS before they sleep, so a batch stepped every few
 * hundred microseconds never pays a wake-up.
 *
 * Determinism: a chunk is a fixed range of independent loops; which thread runs it changes no bit.
 * One dispatcher at a time: a second thread dispatching while the pool is busy runs its chunks itself,
 * one after the other (same results). Each worker has its own slot: the dispatcher writes the job and
 * then bumps the slot's generation (release); the worker reads the job after seeing it (acquire) and
 * publishes `done = generation` when finished. After fork() the child has no workers (pthread_atfork). */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <time.h>

#include "urvm_pool.h"

#define POOL_MAX 63
#define POOL_SPIN_NS 300000L   /* 0.3 ms */

typedef struct {
  pthread_t thread;
  pthread_mutex_t mx;
  pthread_cond_t cv;
  atomic_ulong gen;      /* bumped by the dispatcher: a new job */
  atomic_ulong done;     /* = gen when the job ran */
  atomic_int sleeping;
  urvm_pool_fn fn;
  void* ctx;
  int chunk;
} Slot;

static Slot slots[POOL_MAX];
static int started = 0;
static pthread_mutex_t dispatch = PTHREAD_MUTEX_INITIALIZER;
static pthread_once_t fork_once = PTHREAD_ONCE_INIT;

static long long now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void pause_cpu(void) {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

/* Spin until *word != seen (returns 1), for at most POOL_SPIN_NS (returns 0). */
static int spin_until_changed(atomic_ulong* word, unsigned long seen) {
  long long t0 = now_ns();
  for (int i = 1;; i++) {
    if (atomic_load_explicit(word, memory_order_acquire) != seen) return 1;
    pause_cpu();
    if ((i & 255) == 0 && now_ns() - t0 > POOL_SPIN_NS) return 0;
  }
}

static void* worker(void* arg) {
  Slot* s = arg;
  unsigned long seen = 0;   /* the slot's gen at creation: a job may be posted before this thread runs */
  for (;;) {
    if (!spin_until_changed(&s->gen, seen)) {
      pthread_mutex_lock(&s->mx);
      atomic_store(&s->sleeping, 1);          /* seq_cst: the dispatcher sees it or we see its gen */
      while (atomic_load(&s->gen) == seen) pthread_cond_wait(&s->cv, &s->mx);
      atomic_store(&s->sleeping, 0);
      pthread_mutex_unlock(&s->mx);
    }
    seen = atomic_load_explicit(&s->gen, memory_order_acquire);
    s->fn(s->ctx, s->chunk);
    atomic_store_explicit(&s->done, seen, memory_order_release);
  }
  return NULL;
}

static void after_fork_child(void) {
  /* the workers are the parent's; the child starts again with none */
  started = 0;
  pthread_mutex_init(&dispatch, NULL);
}

static void install_fork_handler(void) { pthread_atfork(NULL, NULL, after_fork_child); }

/* Starts workers up to `want`; returns how many of them there are (at most `want`). */
static int ensure_workers(int want) {
  if (want > POOL_MAX) want = POOL_MAX;
  while (started < want) {
    Slot* s = &slots[started];
    pthread_mutex_init(&s->mx, NULL);
    pthread_cond_init(&s->cv, NULL);
    atomic_store(&s->gen, 0);
    atomic_store(&s->done, 0);
    atomic_store(&s->sleeping, 0);
    if (pthread_create(&s->thread, NULL, worker, s)) break;
    pthread_detach(s->thread);
    started++;
  }
  return started < want ? started : want;
}

/* fn(ctx, c) for c in [0, count): chunk 0 here, the others on the pool's workers (or here, one after
 * the other, when the pool is busy or cannot start threads). Returns when every chunk ran. */
void urvm_pool_run(int count, urvm_pool_fn fn, void* ctx) {
  pthread_once(&fork_once, install_fork_handler);
  if (count <= 1 || pthread_mutex_trylock(&dispatch)) {
    for (int c = 0; c < count; c++) fn(ctx, c);
    return;
  }
  int workers = ensure_workers(count - 1);
  unsigned long gens[POOL_MAX];
  for (int w = 0; w < workers; w++) {
    Slot* s = &slots[w];
    s->fn = fn;
    s->ctx = ctx;
    s->chunk = w + 1;
    gens[w] = atomic_load(&s->gen) + 1;
    atomic_store(&s->gen, gens[w]);            /* seq_cst, paired with the worker's `sleeping` */
    if (atomic_load(&s->sleeping)) {
      pthread_mutex_lock(&s->mx);
      pthread_cond_signal(&s->cv);
      pthread_mutex_unlock(&s->mx);
    }
  }
  fn(ctx, 0);
  for (int c = workers + 1; c < count; c++) fn(ctx, c);   /* chunks beyond the pool's size */
  for (int w = 0; w < workers; w++) {
    long long t0 = now_ns();
    for (int i = 1; atomic_load_explicit(&slots[w].done, memory_order_acquire) != gens[w]; i++) {
      pause_cpu();
      if ((i & 255) == 0 && now_ns() - t0 > POOL_SPIN_NS) sched_yield();
    }
  }
  pthread_mutex_unlock(&dispatch);
}
