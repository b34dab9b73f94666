/* urvm_layout.h: the layout tables of the records Python reads or writes (urvm_mj/native/layouts.py
 * builds its ctypes structures and array views from them, never from a copy of the order).
 *
 * A record is a C struct (unit URVM_LU_BYTES: offsets and counts in bytes) or a row of doubles (unit
 * URVM_LU_DOUBLES: offsets and counts in doubles). A field of a row may grow with the record's
 * dimensions n (joints), h (thrusters) and d (a third one the record names: the sliding-mode DOFs of the
 * controller diagnostics, the controlled DOFs of the centralized output): offset = off + off_n n +
 * off_h h + off_d d, count likewise; count -1: to the end of the record (a tail whose length the
 * record's owner reports).
 *
 * Each table is defined next to its record, one line per field:
 *   static const UrvmLayoutField loop_fields[] = { URVM_SFIELD(UrvmLoop, m, URVM_LT_PTR), ... };
 *   const UrvmLayout urvm_layout_loop = URVM_STRUCT_LAYOUT("loop", UrvmLoop, loop_fields);
 * and registered in urvm_layout.c (an extern below and one line of its registry). */
#ifndef URVM_LAYOUT_H
#define URVM_LAYOUT_H

#include <stddef.h>

enum { URVM_LT_DOUBLE = 1, URVM_LT_INT = 2, URVM_LT_INT64 = 3, URVM_LT_PTR = 4 /* any pointer */ };
enum { URVM_LU_BYTES = 1, URVM_LU_DOUBLES = 8 };

typedef struct {
  const char* name;
  int off, count, type;
  int off_n, off_h, count_n, count_h;
  int off_d, count_d;
} UrvmLayoutField;

typedef struct {
  const char* record;
  int unit;                          /* URVM_LU_BYTES or URVM_LU_DOUBLES */
  int size, size_n, size_h;          /* the record's size (as the offsets) */
  int nfields;
  const UrvmLayoutField* fields;
  int size_d;
} UrvmLayout;

#define URVM_NFIELDS(a) ((int)(sizeof(a)/sizeof((a)[0])))
/* a struct member, its size in bytes */
#define URVM_SFIELD(S, f, type) {#f, (int)offsetof(S, f), (int)sizeof(((S*)0)->f), type, 0, 0, 0, 0, 0, 0}
/* count doubles of a row at offset off */
#define URVM_DFIELD(name, off, count) {name, off, count, URVM_LT_DOUBLE, 0, 0, 0, 0, 0, 0}
/* a row field that grows with n and h */
#define URVM_DFIELD_NH(name, off, off_n, off_h, count, count_n, count_h) \
  {name, off, count, URVM_LT_DOUBLE, off_n, off_h, count_n, count_h, 0, 0}
/* a row field that grows with n, h and d */
#define URVM_DFIELD_NHD(name, off, off_n, off_h, off_d, count, count_n, count_h, count_d) \
  {name, off, count, URVM_LT_DOUBLE, off_n, off_h, count_n, count_h, off_d, count_d}
#define URVM_STRUCT_LAYOUT(rec, S, fields) \
  {rec, URVM_LU_BYTES, (int)sizeof(S), 0, 0, URVM_NFIELDS(fields), fields, 0}
#define URVM_ROW_LAYOUT(rec, size, size_n, size_h, fields) \
  {rec, URVM_LU_DOUBLES, size, size_n, size_h, URVM_NFIELDS(fields), fields, 0}
#define URVM_ROW_LAYOUT_NHD(rec, size, size_n, size_h, size_d, fields) \
  {rec, URVM_LU_DOUBLES, size, size_n, size_h, URVM_NFIELDS(fields), fields, size_d}

/* the tables (weak: a unit not built into this library leaves its record unregistered) */
#define URVM_LAYOUT_DECL(sym) extern const UrvmLayout sym __attribute__((weak))
URVM_LAYOUT_DECL(urvm_layout_model_header);   /* urvm_model.c */
URVM_LAYOUT_DECL(urvm_layout_model_body);     /* urvm_model.c */
URVM_LAYOUT_DECL(urvm_layout_ctl_header);     /* urvm_control.c */
URVM_LAYOUT_DECL(urvm_layout_ctl_gain);       /* urvm_control.c */
URVM_LAYOUT_DECL(urvm_layout_ctl_thruster);   /* urvm_control.c */
URVM_LAYOUT_DECL(urvm_layout_ctl_state);      /* urvm_control.c */
URVM_LAYOUT_DECL(urvm_layout_ctl_diag);       /* urvm_control.c */
URVM_LAYOUT_DECL(urvm_layout_cen_header);     /* urvm_centralized.c */
URVM_LAYOUT_DECL(urvm_layout_cen_output);     /* urvm_centralized.c */
URVM_LAYOUT_DECL(urvm_layout_loop);           /* urvm_loop.c */
URVM_LAYOUT_DECL(urvm_layout_station_obs);    /* urvm_env.c */
URVM_LAYOUT_DECL(urvm_layout_obs_row);        /* urvm_env.c */
URVM_LAYOUT_DECL(urvm_layout_replay);         /* urvm_replay.c */
URVM_LAYOUT_DECL(urvm_layout_record_row);     /* urvm_record.c */

/* The exported lookup (Python binds these; no C unit calls them).
 * urvm_layout_record(i): the name of registered record i, NULL past the last.
 * urvm_layout_size: the record's size for dimensions n, h, d (bytes or doubles: *unit), -1 if unknown.
 * urvm_layout_field: field i of the record at n, h, d; 0, 1 past the last field, -1 unknown record. */
const char* urvm_layout_record(int i);
int urvm_layout_size(const char* record, int n, int h, int d, int* unit);
int urvm_layout_field(const char* record, int i, int n, int h, int d, const char** name, int* offset,
                      int* count, int* type);

#endif /* URVM_LAYOUT_H */
