/* The bridge of hooptruss-cosim's FMU binary: all the Python C-API work.
 *
 * Compiled against the Python.h of the build's Python and loaded by the FMU's binary
 * (fmi2.c / fmi3.c) only after libpython is in the process with global symbols, so its
 * undefined Py* symbols resolve there. It starts the interpreter when none runs (as the build
 * environment's interpreter, without Python's signal handlers, the host's dispositions kept),
 * never finalises it, and turns every Python exception into an FMI error status whose
 * traceback goes to the FMU's logger. Values move as buffers: the slave plans each value
 * reference list once (_buffer_plan, fmus/slave_common.py); that function, bound once per list
 * and instance (kept here), then receives a numpy array over the host's values on every call
 * (made by the slave's _buffer_view from a memoryview, and kept with the list while the host
 * passes the same buffer again, as a master moving values through buffers of its own does). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bridge.h"

#define EXPORT __attribute__((visibility("default")))

/* a value reference list seen before, the slave's function moving its values (bound once) and
 * the array over the host's buffer of the last call (buf, nbuf values) */
#define MOVES 32
typedef struct {
    int kind, setting;
    size_t n;
    unsigned *vrs;
    PyObject *move;
    void *buf;
    size_t nbuf;
    PyObject *arr;
} move_entry;

typedef struct {
    PyObject *slave, *queue, *strings;
    PyObject *do_step; /* the slave's do_step, bound once */
    PyObject *view;    /* the slave's _buffer_view, bound once */
    move_entry moves[MOVES];
    int nmoves;
    cb_log_fn log;
    void *ctx;
    int logging, fmi, visible;
    char *resources, *module, *cls, *name;
} inst;

typedef struct {
    PyObject *obj;   /* the slave's state object */
    PyObject *bytes; /* its serialisation, once asked for */
} state;

static size_t ITEMSIZE[] = {sizeof(double), sizeof(int), sizeof(int), 1};

/* -- messages ------------------------------------------------------------------------ */
static void emit(inst *I, int status, const char *category, const char *msg) {
    if (I->log && (I->logging || status >= CB_ERROR))
        I->log(I->ctx, status, category, msg);
}

/* The pending Python exception as text (its traceback), cleared; never fails. */
static char *exception_text(void) {
    PyObject *t, *v, *tb;
    PyErr_Fetch(&t, &v, &tb);
    if (!t) return strdup("unknown error");
    PyErr_NormalizeException(&t, &v, &tb);
    if (tb && v) PyException_SetTraceback(v, tb);
    char *out = NULL;
    PyObject *mod = PyImport_ImportModule("traceback");
    PyObject *lines = mod ? PyObject_CallMethod(mod, "format_exception", "OOO", t, v ? v : Py_None,
                                                tb ? tb : Py_None) : NULL;
    PyObject *sep = lines ? PyUnicode_FromString("") : NULL;
    PyObject *joined = sep ? PyUnicode_Join(sep, lines) : NULL;
    if (joined) {
        const char *s = PyUnicode_AsUTF8(joined);
        if (s) out = strdup(s);
    }
    if (!out) {
        PyErr_Clear();
        PyObject *s = v ? PyObject_Str(v) : NULL;
        const char *c = s ? PyUnicode_AsUTF8(s) : NULL;
        out = strdup(c ? c : "unknown error");
        Py_XDECREF(s);
    }
    PyErr_Clear();
    Py_XDECREF(joined); Py_XDECREF(sep); Py_XDECREF(lines); Py_XDECREF(mod);
    Py_XDECREF(t); Py_XDECREF(v); Py_XDECREF(tb);
    return out;
}

/* Log the pending exception with status error; returns CB_ERROR. */
static int fail_exc(inst *I, const char *what) {
    char *text = exception_text();
    size_t n = strlen(text) + strlen(what) + 64;
    char *msg = malloc(n);
    if (msg) {
        snprintf(msg, n, "%s: %s: %s", I->name ? I->name : "?", what, text);
        emit(I, CB_ERROR, "logStatusError", msg);
        free(msg);
    }
    free(text);
    return CB_ERROR;
}

/* Forward the slave's queued log messages; the worst status among them. */
static int drain(inst *I) {
    if (!I->queue || !PyList_Check(I->queue) || PyList_GET_SIZE(I->queue) == 0) return CB_OK;
    int worst = CB_OK;
    Py_ssize_t n = PyList_GET_SIZE(I->queue);
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *m = PyList_GET_ITEM(I->queue, i);
        PyObject *st = PyObject_GetAttrString(m, "status");
        PyObject *cat = PyObject_GetAttrString(m, "category");
        PyObject *txt = PyObject_GetAttrString(m, "msg");
        long status = st ? PyLong_AsLong(st) : CB_ERROR;
        if (status < 0 || status > CB_FATAL) status = CB_ERROR;
        PyErr_Clear();
        PyObject *ts = txt ? PyObject_Str(txt) : NULL;
        const char *c = cat && PyUnicode_Check(cat) ? PyUnicode_AsUTF8(cat) : NULL;
        const char *s = ts ? PyUnicode_AsUTF8(ts) : NULL;
        PyErr_Clear();
        emit(I, (int)status, c ? c : "logAll", s ? s : "(message not readable)");
        if (status > worst && !(c && strcmp(c, "logAll") == 0)) worst = (int)status;
        Py_XDECREF(st); Py_XDECREF(cat); Py_XDECREF(txt); Py_XDECREF(ts);
    }
    if (PyList_SetSlice(I->queue, 0, n, NULL) < 0) PyErr_Clear();
    return worst;
}

static int finish(inst *I, int status) {
    int d = drain(I);
    return d > status ? d : status;
}

/* Python can run here: initialised, not being finalised. */
static int python_usable(void) {
    if (!Py_IsInitialized()) return 0;
#if PY_VERSION_HEX >= 0x030D0000
    if (Py_IsFinalizing()) return 0;
#else
    if (_Py_IsFinalizing()) return 0;
#endif
    return 1;
}

#define ENTER(I, errval)                                                              \
    if (!python_usable()) {                                                           \
        emit(I, CB_ERROR, "logStatusError", "the Python interpreter was finalised"); \
        return errval;                                                                \
    }                                                                                 \
    PyGILState_STATE gil_ = PyGILState_Ensure();
#define LEAVE() PyGILState_Release(gil_);

/* -- the interpreter ------------------------------------------------------------------- */
static int cb_start(const char *executable, char *err, size_t n) {
    if (Py_IsInitialized()) return CB_OK;
    int sigs[] = {SIGINT, SIGPIPE, SIGXFSZ, SIGTERM};
    struct sigaction saved[4];
    for (int i = 0; i < 4; i++) sigaction(sigs[i], NULL, &saved[i]);
    PyConfig config;
    PyConfig_InitPythonConfig(&config);
    config.install_signal_handlers = 0;
    config.parse_argv = 0;
    config.configure_c_stdio = 0;
    PyStatus status = PyStatus_Ok();
    if (executable && *executable) {
        status = PyConfig_SetBytesString(&config, &config.program_name, executable);
        if (!PyStatus_Exception(status))
            status = PyConfig_SetBytesString(&config, &config.executable, executable);
    }
    if (!PyStatus_Exception(status)) status = Py_InitializeFromConfig(&config);
    PyConfig_Clear(&config);
    if (!PyStatus_Exception(status)) {
        /* importing _signal sets a C handler for SIGINT whatever install_signal_handlers says:
         * import it now, then put the host's dispositions back */
        PyObject *m = PyImport_ImportModule("_signal");
        if (!m) PyErr_Clear();
        Py_XDECREF(m);
    }
    for (int i = 0; i < 4; i++) sigaction(sigs[i], &saved[i], NULL);
    if (PyStatus_Exception(status)) {
        snprintf(err, n, "starting Python (%s) failed: %s%s%s", executable ? executable : "",
                 status.func ? status.func : "", status.func ? ": " : "",
                 status.err_msg ? status.err_msg : "exit requested");
        return CB_ERROR;
    }
    PyEval_SaveThread(); /* the GIL is taken per call with PyGILState_Ensure */
    return CB_OK;
}

/* -- instances ------------------------------------------------------------------------- */
static PyObject *make_slave(inst *I) {
    PyObject *path = PySys_GetObject("path"); /* borrowed */
    PyObject *res = PyUnicode_DecodeFSDefault(I->resources);
    if (!res) return NULL;
    int has = path ? PySequence_Contains(path, res) : 1;
    if (has == 0 && PyList_Insert(path, 0, res) < 0) { Py_DECREF(res); return NULL; }
    PyObject *mod = PyImport_ImportModule(I->module);
    PyObject *cls = mod ? PyObject_GetAttrString(mod, I->cls) : NULL;
    PyObject *args = cls ? PyTuple_New(0) : NULL;
    PyObject *kw = args ? Py_BuildValue("{s:s,s:O,s:O}", "instance_name", I->name, "resources", res,
                                        "visible", I->visible ? Py_True : Py_False) : NULL;
    PyObject *slave = kw ? PyObject_Call(cls, args, kw) : NULL;
    Py_XDECREF(kw); Py_XDECREF(args); Py_XDECREF(cls); Py_XDECREF(mod); Py_DECREF(res);
    return slave;
}

static void drop_moves(inst *I) {
    for (int i = 0; i < I->nmoves; i++) {
        Py_CLEAR(I->moves[i].move);
        Py_CLEAR(I->moves[i].arr);
        free(I->moves[i].vrs);
    }
    I->nmoves = 0;
}

/* The slave's move for this list (borrowed), planned on first sight (its _buffer_plan), or NULL
 * with the exception set; its entry in *entry. Lists beyond MOVES are planned per call (returned
 * as a new reference in *owned, *entry NULL). */
static PyObject *move_for(inst *I, int kind, int setting, const unsigned *vrs, size_t n, PyObject **owned,
                          move_entry **entry) {
    *owned = NULL;
    *entry = NULL;
    for (int i = 0; i < I->nmoves; i++) {
        move_entry *e = &I->moves[i];
        if (e->kind == kind && e->setting == setting && e->n == n && memcmp(e->vrs, vrs, n * sizeof(unsigned)) == 0) {
            *entry = e;
            return e->move;
        }
    }
    PyObject *mv = PyMemoryView_FromMemory((char *)vrs, (Py_ssize_t)(n * sizeof(unsigned)), PyBUF_READ);
    PyObject *move = mv ? PyObject_CallMethod(I->slave, "_buffer_plan", "iOO", kind, mv, setting ? Py_True : Py_False)
                        : NULL;
    Py_XDECREF(mv);
    if (!move) return NULL;
    unsigned *copy = I->nmoves < MOVES ? malloc(n * sizeof(unsigned)) : NULL;
    if (!copy) { *owned = move; return move; }
    memcpy(copy, vrs, n * sizeof(unsigned));
    move_entry *e = &I->moves[I->nmoves++];
    e->kind = kind; e->setting = setting; e->n = n; e->vrs = copy; e->move = move;
    e->buf = NULL; e->nbuf = 0; e->arr = NULL;
    *entry = e;
    return move;
}

static void drop_slave(inst *I) {
    drop_moves(I);
    Py_CLEAR(I->do_step); Py_CLEAR(I->view); Py_CLEAR(I->queue); Py_CLEAR(I->slave);
    Py_CLEAR(I->strings);
}

static int bind_slave(inst *I) {
    I->slave = make_slave(I);
    if (!I->slave) return fail_exc(I, "the FMU's Python slave cannot be created");
    I->queue = PyObject_GetAttrString(I->slave, "log_queue");
    PyObject *plan = I->queue ? PyObject_GetAttrString(I->slave, "_buffer_plan") : NULL;
    Py_XDECREF(plan);
    I->view = plan ? PyObject_GetAttrString(I->slave, "_buffer_view") : NULL;
    I->do_step = I->view ? PyObject_GetAttrString(I->slave, "do_step") : NULL;
    if (!I->do_step) {
        int s = fail_exc(I, "the FMU's Python slave lacks the buffer methods of this binary");
        drop_slave(I);
        return s;
    }
    return finish(I, CB_OK);
}

static void free_inst_memory(inst *I) {
    free(I->resources); free(I->module); free(I->cls); free(I->name); free(I);
}

static void *cb_instantiate(const char *resources, const char *module, const char *cls,
                            const char *instance_name, int visible, int fmi, cb_log_fn log, void *ctx) {
    inst *I = calloc(1, sizeof(inst));
    if (!I) return NULL;
    I->log = log; I->ctx = ctx; I->fmi = fmi; I->visible = visible; I->logging = 0;
    I->resources = strdup(resources); I->module = strdup(module); I->cls = strdup(cls);
    I->name = strdup(instance_name ? instance_name : "");
    if (!I->resources || !I->module || !I->cls || !I->name) { free_inst_memory(I); return NULL; }
    ENTER(I, (free_inst_memory(I), NULL));
    int s = bind_slave(I);
    if (s >= CB_ERROR) drop_slave(I);
    LEAVE();
    if (s >= CB_ERROR) { free_inst_memory(I); return NULL; }
    return I;
}

static void cb_free(void *h) {
    inst *I = h;
    if (!I) return;
    if (python_usable()) {
        PyGILState_STATE g = PyGILState_Ensure();
        drop_slave(I);
        PyGILState_Release(g);
    } /* else: the interpreter is gone; its objects went with it */
    free_inst_memory(I);
}

static void cb_set_logging(void *h, int on) { ((inst *)h)->logging = on; }

static int cb_reset(void *h) {
    inst *I = h;
    ENTER(I, CB_ERROR);
    drop_slave(I);
    int s = bind_slave(I);
    LEAVE();
    return s;
}

/* -- calls ------------------------------------------------------------------------------- */
static int cb_call(void *h, const char *method) {
    inst *I = h;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *r = PyObject_CallMethod(I->slave, method, NULL);
    if (!r) s = fail_exc(I, method);
    else if (r == Py_False) s = CB_ERROR;
    Py_XDECREF(r);
    s = finish(I, s);
    LEAVE();
    return s;
}

static int cb_setup(void *h, double t0, int has_stop, double stop, int has_tol, double tol) {
    inst *I = h;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *a = PyFloat_FromDouble(t0);
    PyObject *b = has_stop ? PyFloat_FromDouble(stop) : Py_NewRef(Py_None);
    PyObject *c = has_tol ? PyFloat_FromDouble(tol) : Py_NewRef(Py_None);
    PyObject *r = (a && b && c) ? PyObject_CallMethod(I->slave, "setup_experiment", "OOO", a, b, c) : NULL;
    if (!r) s = fail_exc(I, "setup_experiment");
    Py_XDECREF(r); Py_XDECREF(a); Py_XDECREF(b); Py_XDECREF(c);
    s = finish(I, s);
    LEAVE();
    return s;
}

static int cb_do_step(void *h, double t, double dt, int *early, double *last) {
    inst *I = h;
    if (early) *early = 0;
    if (last) *last = t;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *args[2] = {PyFloat_FromDouble(t), PyFloat_FromDouble(dt)};
    PyObject *r = args[0] && args[1] ? PyObject_Vectorcall(I->do_step, args, 2, NULL) : NULL;
    Py_XDECREF(args[0]); Py_XDECREF(args[1]);
    if (!r) s = fail_exc(I, "do_step");
    else if (!PyObject_IsTrue(r)) s = CB_ERROR;
    else if (last) *last = t + dt;
    if (PyErr_Occurred()) s = fail_exc(I, "do_step");
    Py_XDECREF(r);
    s = finish(I, s);
    LEAVE();
    return s;
}

static int cb_move(void *h, int kind, int setting, const unsigned *vrs, size_t n, void *buf, size_t nvalues) {
    inst *I = h;
    if (n == 0) return CB_OK;
    if (kind < 0 || kind > CB_BOOL8) return CB_ERROR;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *owned, *arr = NULL;
    move_entry *e;
    PyObject *move = move_for(I, kind, setting, vrs, n, &owned, &e);
    if (move && e && e->arr && e->buf == buf && e->nbuf == nvalues) {
        arr = Py_NewRef(e->arr); /* the same host buffer as last time: the same array over it */
    } else if (move) {
        PyObject *b = PyMemoryView_FromMemory(buf, (Py_ssize_t)(nvalues * ITEMSIZE[kind]),
                                              setting ? PyBUF_READ : PyBUF_WRITE);
        arr = b ? PyObject_CallFunction(I->view, "iO", kind, b) : NULL;
        Py_XDECREF(b);
        if (arr && e) {
            Py_XSETREF(e->arr, Py_NewRef(arr));
            e->buf = buf; e->nbuf = nvalues;
        }
    }
    PyObject *r = arr ? PyObject_CallOneArg(move, arr) : NULL;
    if (!r) s = fail_exc(I, setting ? "setting values" : "getting values");
    Py_XDECREF(r); Py_XDECREF(arr); Py_XDECREF(owned);
    s = finish(I, s);
    LEAVE();
    return s;
}

static int cb_get(void *h, int kind, const unsigned *vrs, size_t n, void *out, size_t nvalues) {
    return cb_move(h, kind, 0, vrs, n, out, nvalues);
}

static int cb_set(void *h, int kind, const unsigned *vrs, size_t n, const void *values, size_t nvalues) {
    return cb_move(h, kind, 1, vrs, n, (void *)values, nvalues);
}

static PyObject *vr_list(const unsigned *vrs, size_t n) {
    PyObject *l = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; l && i < n; i++) {
        PyObject *v = PyLong_FromUnsignedLong(vrs[i]);
        if (!v) { Py_CLEAR(l); break; }
        PyList_SET_ITEM(l, (Py_ssize_t)i, v);
    }
    return l;
}

static int cb_get_string(void *h, const unsigned *vrs, size_t n, const char **out, size_t nvalues) {
    inst *I = h;
    if (n == 0) return CB_OK;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *l = vr_list(vrs, n);
    PyObject *r = l ? PyObject_CallMethod(I->slave, "get_string", "O", l) : NULL;
    PyObject *seq = r ? PySequence_Fast(r, "get_string must return a sequence") : NULL;
    PyObject *keep = seq ? PyList_New(0) : NULL;
    if (keep && (size_t)PySequence_Fast_GET_SIZE(seq) != nvalues) {
        PyErr_Format(PyExc_ValueError, "get_string returned %zd values for %zu", PySequence_Fast_GET_SIZE(seq),
                     nvalues);
        Py_CLEAR(keep);
    }
    for (size_t i = 0; keep && i < nvalues; i++) {
        PyObject *str = PyObject_Str(PySequence_Fast_GET_ITEM(seq, i));
        PyObject *b = str ? PyUnicode_AsUTF8String(str) : NULL;
        Py_XDECREF(str);
        if (!b || PyList_Append(keep, b) < 0) { Py_XDECREF(b); Py_CLEAR(keep); break; }
        out[i] = PyBytes_AS_STRING(b);
        Py_DECREF(b);
    }
    if (!keep) s = fail_exc(I, "getting strings");
    else { Py_XSETREF(I->strings, keep); } /* alive until the next string get */
    Py_XDECREF(seq); Py_XDECREF(r); Py_XDECREF(l);
    s = finish(I, s);
    LEAVE();
    return s;
}

static int cb_set_string(void *h, const unsigned *vrs, size_t n, const char *const *values, size_t nvalues) {
    inst *I = h;
    if (n == 0) return CB_OK;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *l = vr_list(vrs, n);
    PyObject *v = l ? PyList_New((Py_ssize_t)nvalues) : NULL;
    for (size_t i = 0; v && i < nvalues; i++) {
        PyObject *str = PyUnicode_DecodeUTF8(values[i] ? values[i] : "", (Py_ssize_t)strlen(values[i] ? values[i] : ""),
                                             "replace");
        if (!str) { Py_CLEAR(v); break; }
        PyList_SET_ITEM(v, (Py_ssize_t)i, str);
    }
    PyObject *r = v ? PyObject_CallMethod(I->slave, "set_string", "OO", l, v) : NULL;
    if (!r) s = fail_exc(I, "setting strings");
    Py_XDECREF(r); Py_XDECREF(v); Py_XDECREF(l);
    s = finish(I, s);
    LEAVE();
    return s;
}

/* -- FMU states -------------------------------------------------------------------------- */
static int cb_state_get(void *h, void **out) {
    inst *I = h;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *obj = PyObject_CallMethod(I->slave, "_get_fmu_state", NULL);
    if (!obj) s = fail_exc(I, "getting the FMU state");
    else {
        state *st = *out;
        if (!st) st = calloc(1, sizeof(state));
        if (!st) { Py_DECREF(obj); s = CB_ERROR; }
        else { Py_XSETREF(st->obj, obj); Py_CLEAR(st->bytes); *out = st; }
    }
    s = finish(I, s);
    LEAVE();
    return s;
}

static int cb_state_set(void *h, void *p) {
    inst *I = h;
    state *st = p;
    if (!st || !st->obj) return CB_ERROR;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *r = PyObject_CallMethod(I->slave, "_set_fmu_state", "O", st->obj);
    if (!r) s = fail_exc(I, "setting the FMU state");
    Py_XDECREF(r);
    s = finish(I, s);
    LEAVE();
    return s;
}

static void cb_state_free(void *p) {
    state *st = p;
    if (!st) return;
    if (python_usable()) {
        PyGILState_STATE g = PyGILState_Ensure();
        Py_CLEAR(st->obj); Py_CLEAR(st->bytes);
        PyGILState_Release(g);
    }
    free(st);
}

static int cb_state_size(void *h, void *p, size_t *size) {
    inst *I = h;
    state *st = p;
    if (!st || !st->obj) return CB_ERROR;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    if (!st->bytes) {
        PyObject *b = PyObject_CallMethod(I->slave, "_fmu_state_to_bytes", "O", st->obj);
        if (b && !PyBytes_Check(b)) {
            PyErr_SetString(PyExc_TypeError, "_fmu_state_to_bytes must return bytes");
            Py_CLEAR(b);
        }
        if (!b) s = fail_exc(I, "serialising the FMU state");
        st->bytes = b;
    }
    if (st->bytes) *size = (size_t)PyBytes_GET_SIZE(st->bytes);
    s = finish(I, s);
    LEAVE();
    return s;
}

static int cb_state_serialize(void *h, void *p, char *out, size_t size) {
    size_t have = 0;
    int s = cb_state_size(h, p, &have);
    if (s >= CB_ERROR) return s;
    state *st = p;
    if (size < have) {
        emit(h, CB_ERROR, "logStatusError", "the buffer for the serialised FMU state is too small");
        return CB_ERROR;
    }
    memcpy(out, PyBytes_AS_STRING(st->bytes), have); /* bytes are immutable: no GIL needed */
    return s;
}

static int cb_state_deserialize(void *h, const char *bytes, size_t size, void **out) {
    inst *I = h;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *b = PyBytes_FromStringAndSize(bytes, (Py_ssize_t)size);
    PyObject *obj = b ? PyObject_CallMethod(I->slave, "_fmu_state_from_bytes", "O", b) : NULL;
    if (!obj) s = fail_exc(I, "deserialising the FMU state");
    else {
        state *st = *out;
        if (!st) st = calloc(1, sizeof(state));
        if (!st) { Py_DECREF(obj); s = CB_ERROR; }
        else { Py_XSETREF(st->obj, obj); Py_CLEAR(st->bytes); *out = st; }
    }
    Py_XDECREF(b);
    s = finish(I, s);
    LEAVE();
    return s;
}

/* -- input derivatives (fmi2SetRealInputDerivatives) -------------------------------------- */
static int cb_set_input_derivatives(void *h, const unsigned *vrs, size_t n, const int *orders, const double *values) {
    inst *I = h;
    if (n == 0) return CB_OK;
    ENTER(I, CB_ERROR);
    int s = CB_OK;
    PyObject *l = vr_list(vrs, n);
    PyObject *o = l ? PyList_New((Py_ssize_t)n) : NULL;
    PyObject *v = o ? PyList_New((Py_ssize_t)n) : NULL;
    for (size_t i = 0; v && i < n; i++) {
        PyObject *k = PyLong_FromLong(orders[i]);
        PyObject *x = k ? PyFloat_FromDouble(values[i]) : NULL;
        if (!x) { Py_XDECREF(k); Py_CLEAR(v); break; }
        PyList_SET_ITEM(o, (Py_ssize_t)i, k);
        PyList_SET_ITEM(v, (Py_ssize_t)i, x);
    }
    PyObject *r = v ? PyObject_CallMethod(I->slave, "set_real_input_derivatives", "OOO", l, o, v) : NULL;
    if (!r) s = fail_exc(I, "setting input derivatives");
    else if (r == Py_False) s = CB_ERROR;
    Py_XDECREF(r); Py_XDECREF(v); Py_XDECREF(o); Py_XDECREF(l);
    s = finish(I, s);
    LEAVE();
    return s;
}

static const cb_api API = {
    COSIM_BRIDGE_ABI, cb_start, cb_instantiate, cb_free, cb_set_logging, cb_call, cb_setup, cb_do_step,
    cb_get, cb_set, cb_get_string, cb_set_string, cb_state_get, cb_state_set, cb_state_free,
    cb_state_size, cb_state_serialize, cb_state_deserialize, cb_reset, cb_set_input_derivatives,
};

EXPORT const cb_api *cosim_bridge_api(void) { return &API; }

/* the Python version this bridge was compiled for: "3.11" */
EXPORT const char *cosim_bridge_python(void) {
    return Py_STRINGIFY(PY_MAJOR_VERSION) "." Py_STRINGIFY(PY_MINOR_VERSION);
}
