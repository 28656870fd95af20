/* The raw FMI calls of the FMU slaves' hot path, as Python builtins (cosim/slaves/fmicall.py).
 *
 * A ctypes function pointer converts its arguments through ctypes' generic machinery on every
 * call (microseconds); these builtins take the same arguments (integer addresses, floats) with
 * METH_FASTCALL and call the same standard FMI function. Each builtin is bound to one function
 * address (its self, a Python int). The _hold variants keep the GIL during the call (for a
 * binary that runs Python in this process and takes the GIL anyway) and, like ctypes'
 * PYFUNCTYPE, raise a Python exception the call left set; the others release it, like CFUNCTYPE.
 *
 *   getset(component, vr_address, n, buffer_address) -> status   fmi2Get/Set<Type>
 *   dostep(component, t, h, flag) -> status                       fmi2DoStep
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

typedef int (*getset_fn)(void *, const void *, size_t, void *);
typedef int (*dostep_fn)(void *, double, double, int);

static int pointer_arg(PyObject *o, void **out) {
    if (o == Py_None) { *out = NULL; return 0; }
    void *p = PyLong_AsVoidPtr(o);
    if (p == NULL && PyErr_Occurred()) return -1;
    *out = p;
    return 0;
}

static int getset_args(PyObject *self, PyObject *const *args, Py_ssize_t nargs, getset_fn *f, void **c,
                       void **vr, size_t *n, void **buf) {
    if (nargs != 4) {
        PyErr_Format(PyExc_TypeError, "an FMI get/set takes 4 arguments (component, vr, n, buffer), %zd given",
                     nargs);
        return -1;
    }
    void *fp;
    if (pointer_arg(self, &fp) < 0 || pointer_arg(args[0], c) < 0 || pointer_arg(args[1], vr) < 0 ||
        pointer_arg(args[3], buf) < 0)
        return -1;
    *n = PyLong_AsSize_t(args[2]);
    if (*n == (size_t)-1 && PyErr_Occurred()) return -1;
    *f = (getset_fn)fp;
    return 0;
}

static PyObject *getset_hold(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    getset_fn f; void *c, *vr, *buf; size_t n;
    if (getset_args(self, args, nargs, &f, &c, &vr, &n, &buf) < 0) return NULL;
    int s = f(c, vr, n, buf);
    if (PyErr_Occurred()) return NULL;
    return PyLong_FromLong(s);
}

static PyObject *getset_release(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    getset_fn f; void *c, *vr, *buf; size_t n;
    if (getset_args(self, args, nargs, &f, &c, &vr, &n, &buf) < 0) return NULL;
    int s;
    Py_BEGIN_ALLOW_THREADS
    s = f(c, vr, n, buf);
    Py_END_ALLOW_THREADS
    return PyLong_FromLong(s);
}

static int dostep_args(PyObject *self, PyObject *const *args, Py_ssize_t nargs, dostep_fn *f, void **c,
                       double *t, double *h, int *flag) {
    if (nargs != 4) {
        PyErr_Format(PyExc_TypeError, "an FMI doStep takes 4 arguments (component, t, h, flag), %zd given", nargs);
        return -1;
    }
    void *fp;
    if (pointer_arg(self, &fp) < 0 || pointer_arg(args[0], c) < 0) return -1;
    *t = PyFloat_AsDouble(args[1]);
    if (*t == -1.0 && PyErr_Occurred()) return -1;
    *h = PyFloat_AsDouble(args[2]);
    if (*h == -1.0 && PyErr_Occurred()) return -1;
    long b = PyLong_AsLong(args[3]);
    if (b == -1 && PyErr_Occurred()) return -1;
    *flag = (int)b;
    *f = (dostep_fn)fp;
    return 0;
}

static PyObject *dostep_hold(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    dostep_fn f; void *c; double t, h; int flag;
    if (dostep_args(self, args, nargs, &f, &c, &t, &h, &flag) < 0) return NULL;
    int s = f(c, t, h, flag);
    if (PyErr_Occurred()) return NULL;
    return PyLong_FromLong(s);
}

static PyObject *dostep_release(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    dostep_fn f; void *c; double t, h; int flag;
    if (dostep_args(self, args, nargs, &f, &c, &t, &h, &flag) < 0) return NULL;
    int s;
    Py_BEGIN_ALLOW_THREADS
    s = f(c, t, h, flag);
    Py_END_ALLOW_THREADS
    return PyLong_FromLong(s);
}

static PyMethodDef CALLS[] = {
    {"getset_hold", (PyCFunction)(void (*)(void))getset_hold, METH_FASTCALL, "fmi2Get/Set<Type>, GIL held"},
    {"getset_release", (PyCFunction)(void (*)(void))getset_release, METH_FASTCALL, "fmi2Get/Set<Type>"},
    {"dostep_hold", (PyCFunction)(void (*)(void))dostep_hold, METH_FASTCALL, "fmi2DoStep, GIL held"},
    {"dostep_release", (PyCFunction)(void (*)(void))dostep_release, METH_FASTCALL, "fmi2DoStep"},
};

/* bind(address, which) -> the builtin `which` (0..3, CALLS' order) calling the function at address */
static PyObject *bind(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "bind(address, which)");
        return NULL;
    }
    void *p;
    if (pointer_arg(args[0], &p) < 0) return NULL;
    if (!p) {
        PyErr_SetString(PyExc_ValueError, "bind: a NULL function address");
        return NULL;
    }
    long which = PyLong_AsLong(args[1]);
    if (which == -1 && PyErr_Occurred()) return NULL;
    if (which < 0 || which > 3) {
        PyErr_SetString(PyExc_ValueError, "bind: which must be 0..3");
        return NULL;
    }
    PyObject *self = PyLong_FromVoidPtr(p);
    if (!self) return NULL;
    PyObject *f = PyCFunction_NewEx(&CALLS[which], self, NULL);
    Py_DECREF(self);
    return f;
}

static PyMethodDef METHODS[] = {
    {"bind", (PyCFunction)(void (*)(void))bind, METH_FASTCALL, "bind(address, which): a raw FMI call builtin"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef MODULE = {PyModuleDef_HEAD_INIT, "_fmicall", "raw FMI calls with METH_FASTCALL", -1,
                                    METHODS};

PyMODINIT_FUNC PyInit__fmicall(void) { return PyModule_Create(&MODULE); }
