#include <Python.h>
#include <stdint.h>
/* A prototype of a lean FMI glue for Python FMUs (benchmarks/bench_lean_glue.py only; not an FMU).
 *
 * What an FMU binary of our own would do per call instead of pythonfmu's: hand Python the
 * value-reference and value arrays as two memoryviews (no list, no value-by-value conversion)
 * and call a method bound once (vectorcall), not looked up by name with a format string.
 * The functions have the FMI 2.0 signatures of fmi2GetReal, fmi2SetReal and fmi2DoStep; the
 * component argument is unused (one bound object).
 */
static PyObject *get_method = NULL, *set_method = NULL, *step_method = NULL;
int glue_bind(PyObject *get, PyObject *set, PyObject *step) {
    PyGILState_STATE g = PyGILState_Ensure();
    Py_XINCREF(get); Py_XINCREF(set); Py_XINCREF(step);
    get_method = get; set_method = set; step_method = step;
    PyGILState_Release(g);
    return 0;
}
int glue_get_real(void *c, const uint32_t *vr, size_t n, double *values) {
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *a = PyMemoryView_FromMemory((char *)vr, (Py_ssize_t)(n * 4), PyBUF_READ);
    PyObject *b = PyMemoryView_FromMemory((char *)values, (Py_ssize_t)(n * 8), PyBUF_WRITE);
    PyObject *args[2] = {a, b};
    PyObject *r = PyObject_Vectorcall(get_method, args, 2, NULL);
    int status = r ? 0 : 3;
    Py_XDECREF(r); Py_DECREF(a); Py_DECREF(b);
    if (!r) PyErr_Clear();
    PyGILState_Release(g);
    return status;
}
int glue_set_real(void *c, const uint32_t *vr, size_t n, const double *values) {
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *a = PyMemoryView_FromMemory((char *)vr, (Py_ssize_t)(n * 4), PyBUF_READ);
    PyObject *b = PyMemoryView_FromMemory((char *)values, (Py_ssize_t)(n * 8), PyBUF_READ);
    PyObject *args[2] = {a, b};
    PyObject *r = PyObject_Vectorcall(set_method, args, 2, NULL);
    int status = r ? 0 : 3;
    Py_XDECREF(r); Py_DECREF(a); Py_DECREF(b);
    if (!r) PyErr_Clear();
    PyGILState_Release(g);
    return status;
}
int glue_do_step(void *c, double t, double h, int nsp) {
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *pt = PyFloat_FromDouble(t), *ph = PyFloat_FromDouble(h);
    PyObject *args[2] = {pt, ph};
    PyObject *r = PyObject_Vectorcall(step_method, args, 2, NULL);
    int status = (r && PyObject_IsTrue(r)) ? 0 : 3;
    Py_XDECREF(r); Py_DECREF(pt); Py_DECREF(ph);
    if (!r) PyErr_Clear();
    PyGILState_Release(g);
    return status;
}
