/* urvm_pool.h: the persistent worker pool of the batched runs (urvm_pool.c). */
#ifndef URVM_POOL_H
#define URVM_POOL_H

/* One chunk of a job: fn(ctx, chunk) for chunk in [0, count). */
typedef void (*urvm_pool_fn)(void* ctx, int chunk);

/* fn(ctx, c) for c in [0, count): chunk 0 on the calling thread, the others on the pool's workers (or
 * here, one after the other, when the pool is busy). Returns when every chunk ran. */
void urvm_pool_run(int count, urvm_pool_fn fn, void* ctx);

#endif /* URVM_POOL_H */
