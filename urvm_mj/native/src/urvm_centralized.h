/* urvm_centralized.h: the compiled CentralizedSMC update (urvm_centralized.c). */
#ifndef URVM_CENTRALIZED_H
#define URVM_CENTRALIZED_H

int urvm_cen_abi(void);
void* urvm_cen_new(const double* mbuf, int mlen, const double* cbuf, int clen);
void urvm_cen_free(void* handle);
int urvm_cen_out_size(const void* handle);
int urvm_cen_in_size(const void* handle);
int urvm_cen_update(void* handle, void* driver, const double* in, double* out);
int urvm_cen_bench(void* handle, void* driver, const double* ins, int count, double* out, double* ns);

#endif /* URVM_CENTRALIZED_H */
