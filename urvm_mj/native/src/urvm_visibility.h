/* Symbol visibility of the plugin's library: functions shared between units but not part of the API
 * Python binds (urvm.h) are URVM_HIDDEN, so the library exports exactly that API and calls between
 * units stay direct. */
#ifndef URVM_VISIBILITY_H
#define URVM_VISIBILITY_H

#if defined(__GNUC__) || defined(__clang__)
#define URVM_HIDDEN __attribute__((visibility("hidden")))
#else
#define URVM_HIDDEN
#endif

#endif /* URVM_VISIBILITY_H */
