/* The interface between an FMU's own binary (fmi2.c, fmi3.c: no Python symbols) and the
 * bridge (bridge.c: the Python C-API work, compiled against the build's Python.h and loaded
 * only once libpython is in the process with global symbols). */
#ifndef COSIM_BRIDGE_H
#define COSIM_BRIDGE_H
#include <stddef.h>

#define COSIM_BRIDGE_ABI 2

/* statuses: the numbers of FMI 2 and FMI 3 alike */
enum { CB_OK = 0, CB_WARNING = 1, CB_DISCARD = 2, CB_ERROR = 3, CB_FATAL = 4 };
/* kinds of value buffers */
enum { CB_FLOAT64 = 0, CB_INT32 = 1, CB_BOOL32 = 2, CB_BOOL8 = 3 };

typedef void (*cb_log_fn)(void *ctx, int status, const char *category, const char *message);

typedef struct cb_api {
    int abi;
    /* start the interpreter unless one runs; err: what failed */
    int (*start)(const char *executable, char *err, size_t n);
    void *(*instantiate)(const char *resources, const char *module, const char *cls,
                         const char *instance_name, int visible, int fmi, cb_log_fn log, void *ctx);
    void (*free_instance)(void *h);
    void (*set_logging)(void *h, int on);
    int (*call)(void *h, const char *method);
    int (*setup)(void *h, double t0, int has_stop, double stop, int has_tol, double tol);
    int (*do_step)(void *h, double t, double dt, int *early, double *last);
    int (*get)(void *h, int kind, const unsigned *vrs, size_t n, void *out, size_t nvalues);
    int (*set)(void *h, int kind, const unsigned *vrs, size_t n, const void *values, size_t nvalues);
    int (*get_string)(void *h, const unsigned *vrs, size_t n, const char **out, size_t nvalues);
    int (*set_string)(void *h, const unsigned *vrs, size_t n, const char *const *values, size_t nvalues);
    int (*state_get)(void *h, void **state);
    int (*state_set)(void *h, void *state);
    void (*state_free)(void *state);
    int (*state_size)(void *h, void *state, size_t *size);
    int (*state_serialize)(void *h, void *state, char *out, size_t size);
    int (*state_deserialize)(void *h, const char *bytes, size_t size, void **state);
    int (*reset)(void *h);
    /* fmi2SetRealInputDerivatives: the orders[i]-th time derivative of Real input vrs[i] */
    int (*set_input_derivatives)(void *h, const unsigned *vrs, size_t n, const int *orders, const double *values);
} cb_api;

#endif
