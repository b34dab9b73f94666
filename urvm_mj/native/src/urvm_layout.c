/* urvm_layout: the registry of the layout tables (urvm_layout.h) and its lookup for Python. */
#include <string.h>

#include "urvm_layout.h"

static const UrvmLayout* const registry[] = {
  &urvm_layout_model_header, &urvm_layout_model_body, &urvm_layout_ctl_header, &urvm_layout_ctl_gain,
  &urvm_layout_ctl_thruster, &urvm_layout_ctl_state, &urvm_layout_ctl_diag,
  &urvm_layout_cen_header, &urvm_layout_cen_output, &urvm_layout_loop, &urvm_layout_station_obs,
  &urvm_layout_obs_row, &urvm_layout_replay, &urvm_layout_record_row,
};

/* registered record i, skipping the tables this build does not define */
static const UrvmLayout* nth(int i) {
  if (i < 0) return NULL;
  for (int k = 0; k < URVM_NFIELDS(registry); k++)
    if (registry[k] && i-- == 0) return registry[k];
  return NULL;
}

static const UrvmLayout* find(const char* record) {
  if (!record) return NULL;
  for (int k = 0; k < URVM_NFIELDS(registry); k++)
    if (registry[k] && !strcmp(registry[k]->record, record)) return registry[k];
  return NULL;
}

const char* urvm_layout_record(int i) {
  const UrvmLayout* L = nth(i);
  return L ? L->record : NULL;
}

int urvm_layout_size(const char* record, int n, int h, int d, int* unit) {
  const UrvmLayout* L = find(record);
  if (!L) return -1;
  if (unit) *unit = L->unit;
  return L->size + L->size_n*n + L->size_h*h + L->size_d*d;
}

int urvm_layout_field(const char* record, int i, int n, int h, int d, const char** name, int* offset,
                      int* count, int* type) {
  const UrvmLayout* L = find(record);
  if (!L) return -1;
  if (i < 0 || i >= L->nfields) return 1;
  const UrvmLayoutField* f = L->fields + i;
  *name = f->name;
  *offset = f->off + f->off_n*n + f->off_h*h + f->off_d*d;
  *count = f->count < 0 ? -1 : f->count + f->count_n*n + f->count_h*h + f->count_d*d;
  *type = f->type;
  return 0;
}
