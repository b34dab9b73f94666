/* urvm_control.h: the compiled station keeper (urvm_control.c): its handle calls, the low-level
 * thruster driver, state I/O, and the compiled ABA / RNEA on a packed model (urvm_model.h). */
#ifndef URVM_CONTROL_H
#define URVM_CONTROL_H

int urvm_ctl_abi(void);
int urvm_ctl_model_record(void);

/* A controller from the packed model and controller buffers (copied). NULL on a bad buffer. */
void* urvm_ctl_new(const double* mbuf, int mlen, const double* cbuf, int clen);
void urvm_ctl_free(void* handle);
void urvm_ctl_reset(void* handle);
/* StationKeeper.__call__ on the measurement in = [t, eta 6, nu 6, q n, qd n, tau n, omega h,
 * has_current, v_f 3, a_f 3]: the held voltages into volts (h); 0 or an error code. */
int urvm_ctl_call(void* handle, const double* in, double* volts, int* updated);
/* ThrusterDriver / ThrustController alone on a wrench (is_wrench) or a thrust demand. */
int urvm_ctl_drive(void* handle, double t, const double* eta, const double* nu, const double* omega,
                   const double* cmd, int is_wrench, int with_u0, double* volts);
int urvm_ctl_due(const void* handle, double t);
int urvm_ctl_sizes(const void* handle, int* out);
const double* urvm_ctl_diag(const void* handle);
int urvm_ctl_diag_size(const void* handle);
int urvm_ctl_error_index(const void* handle);
void urvm_ctl_bind_target(void* handle, double* target);
void urvm_ctl_set_has_target(void* handle, int has);
int urvm_ctl_state_size(const void* handle);
void urvm_ctl_get_state(const void* handle, double* out);
void urvm_ctl_set_state(void* handle, const double* in);
int urvm_ctl_bench(void* handle, const double* ins, int count, int stride, double* ns);

/* The compiled model passes on a packed model buffer (tests: compiled = urvm_mj.model). */
int urvm_ctl_aba(const double* mbuf, int mlen, const double* st, double* out);
int urvm_ctl_rnea(const double* mbuf, int mlen, const double* st, int with_base, double* out);
/* Healey's loads (thrust, tau_L) of one thruster's parameters at count (omega, u_a) pairs. */
void urvm_ctl_loads(const double* P, double rho, int count, const double* om, const double* ua, double* thrust,
                    double* tau_l);

#endif /* URVM_CONTROL_H */
