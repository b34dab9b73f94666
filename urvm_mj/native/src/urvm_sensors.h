/* urvm_sensors.h: the sensors on the Measurement in C, the compiled twin of
 * urvm_mj/control/sensors.py (the readable reference, and the oracle of tests/control/test_sensors.py,
 * bit for bit). A sensor set is an opaque heap block built from the buffer of Sensors.pack(). */
#ifndef URVM_SENSORS_H
#define URVM_SENSORS_H

/* a sensor set from the buffer of Sensors.pack() (len doubles); NULL if the buffer is malformed */
void* urvm_sensors_new(const double* buf, int len);
void urvm_sensors_free(void* p);
/* back to the state just after construction */
void urvm_sensors_reset(void* p);

/* the mutable state as doubles, for handing a run over between this port and the Python one (the
 * layout of Sensors._state in sensors.py) */
int urvm_sensors_state_size(const void* p);
void urvm_sensors_get_state(const void* p, double* out);
void urvm_sensors_set_state(void* p, const double* in);

/* the time of the last update into *t: 1, or 0 before the first (since construction or reset) */
int urvm_sensors_last_time(const void* p, double* t);

/* one controller update at time t: 0 ok, 1 wrong size, 2 time went backwards, 3 t not finite */
int urvm_sensors_apply(void* p, double t, const double* truth, double* measured, int size);

#endif /* URVM_SENSORS_H */
