/*
 * kg_outputs.h: functions with several outputs (the derivatives) in a kanegen extension.
 * Plain C (C99), copied into a generated package beside kg_extension.h only when one of
 * its functions has several outputs; include after kg_extension.h.
 *
 * Such a function is wrapped twice: KG_FUNCTION makes the packed entry point, whose one
 * output row holds the outputs one after another (all of kg_dispatch's argument
 * handling, batching and threads apply), and kg_split_outputs cuts its result into a
 * tuple of arrays of shapes batch + shape_k. out= is then a tuple of C-contiguous,
 * writable float64 arrays of those shapes, not sharing memory with each other; they are
 * filled from the packed result (so they may alias an input) and returned.
 */
#ifndef KG_OUTPUTS_H
#define KG_OUTPUTS_H

#ifndef KG_EXTENSION_H
#error "include kg_extension.h before kg_outputs.h"
#endif

/* Arguments a packed call may get: the inputs, the parameters by name, p and threads. */
#define KG_MAX_ARGS (KG_MAX_IN + KG_N_PARAMS + 4)

typedef PyObject *(*kg_entry_fn)(PyObject *, PyObject *const *, Py_ssize_t, PyObject *);

/* `given` (a new reference) checked as output k of shape dims[0..nd), or a new array. */
static PyArrayObject *
kg_split_target(const kg_func *f, PyObject *given, int nd, const npy_intp *dims)
{
    PyArrayObject *o;
    if (given == NULL) {
        return (PyArrayObject *)PyArray_SimpleNew(nd, (npy_intp *)dims, NPY_DOUBLE);
    }
    if (!PyArray_Check(given)) {
        PyErr_Format(PyExc_TypeError, "%s: out must be a tuple of numpy.ndarray, got %.200s",
                     f->name, Py_TYPE(given)->tp_name);
        return NULL;
    }
    o = (PyArrayObject *)given;
    if (PyArray_TYPE(o) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(o)) {
        PyErr_Format(PyExc_TypeError, "%s: out must have dtype float64, got %R", f->name,
                     (PyObject *)PyArray_DESCR(o));
        return NULL;
    }
    if (PyArray_NDIM(o) != nd ||
        memcmp(PyArray_DIMS(o), dims, (size_t)nd * sizeof(npy_intp)) != 0) {
        PyObject *want = kg_shape_tuple(nd, dims);
        PyObject *got = kg_shape_tuple(PyArray_NDIM(o), PyArray_DIMS(o));
        if (want != NULL && got != NULL) {
            PyErr_Format(PyExc_ValueError, "%s: out must have shape %R, got %R", f->name,
                         want, got);
        }
        Py_XDECREF(want);
        Py_XDECREF(got);
        return NULL;
    }
    if (!PyArray_IS_C_CONTIGUOUS(o) || !PyArray_ISALIGNED(o) || !PyArray_ISWRITEABLE(o)) {
        PyErr_Format(PyExc_ValueError, "%s: out must be C-contiguous, aligned and writable",
                     f->name);
        return NULL;
    }
    Py_INCREF(given);
    return o;
}

/* The tuple of n_out outputs (ranks ndim, shapes concatenated in shapes, sizes) of the
   packed entry point `packed` of descriptor `f`, called without out=. */
static PyObject *
kg_split_outputs(const kg_func *f, kg_entry_fn packed, int n_out, const int *ndim,
                 const npy_intp *shapes, const npy_intp *sizes, PyObject *self,
                 PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames)
{
    PyObject *call[KG_MAX_ARGS];
    PyObject *out_obj = NULL, *names = NULL, *whole = NULL, *result = NULL;
    PyArrayObject *parts[KG_MAX_ARGS];
    Py_ssize_t nkw = kwnames == NULL ? 0 : PyTuple_GET_SIZE(kwnames), k, kept = 0;
    npy_intp dims[NPY_MAXDIMS], n = 1, b, offset = 0, total = f->out_size;
    const npy_intp *shape = shapes;
    const double *src;
    int batch_nd, j, i;

    if (nargs + nkw > KG_MAX_ARGS || n_out > KG_MAX_ARGS) {
        PyErr_Format(PyExc_TypeError, "%s: too many arguments", f->name);
        return NULL;
    }
    for (k = 0; k < nargs; ++k) {
        call[k] = args[k];
    }
    if (nkw > 0) {
        names = PyTuple_New(nkw);
        if (names == NULL) {
            return NULL;
        }
        for (k = 0; k < nkw; ++k) {
            PyObject *key = PyTuple_GET_ITEM(kwnames, k);
            if (PyUnicode_Check(key) && PyUnicode_CompareWithASCIIString(key, "out") == 0) {
                out_obj = args[nargs + k];
                continue;
            }
            Py_INCREF(key);
            PyTuple_SET_ITEM(names, kept, key);
            call[nargs + kept] = args[nargs + k];
            ++kept;
        }
        if (_PyTuple_Resize(&names, kept) < 0) {
            return NULL;
        }
    }
    if (out_obj == Py_None) {
        out_obj = NULL;
    }
    if (out_obj != NULL && (!PyTuple_Check(out_obj) || PyTuple_GET_SIZE(out_obj) != n_out)) {
        PyErr_Format(PyExc_TypeError, "%s: out must be a tuple of %d arrays, got %.200s",
                     f->name, n_out, Py_TYPE(out_obj)->tp_name);
        Py_XDECREF(names);
        return NULL;
    }
    whole = packed(self, call, nargs, kept > 0 ? names : NULL);
    Py_XDECREF(names);
    if (whole == NULL) {
        return NULL;
    }
    batch_nd = PyArray_NDIM((PyArrayObject *)whole) - 1;
    for (j = 0; j < batch_nd; ++j) {
        dims[j] = PyArray_DIMS((PyArrayObject *)whole)[j];
        n *= dims[j];
    }
    for (i = 0; i < n_out; ++i) {
        parts[i] = NULL;
    }
    for (i = 0; i < n_out; shape += ndim[i], ++i) {
        double *dst;
        if (batch_nd + ndim[i] > NPY_MAXDIMS) {
            PyErr_Format(PyExc_ValueError, "%s: result would have %d dimensions (maximum %d)",
                         f->name, batch_nd + ndim[i], (int)NPY_MAXDIMS);
            goto done;
        }
        for (j = 0; j < ndim[i]; ++j) {
            dims[batch_nd + j] = shape[j];
        }
        parts[i] = kg_split_target(f, out_obj ? PyTuple_GET_ITEM(out_obj, i) : NULL,
                                   batch_nd + ndim[i], dims);
        if (parts[i] == NULL) {
            goto done;
        }
        dst = (double *)PyArray_DATA(parts[i]);
        for (j = 0; j < i; ++j) {
            if (kg_overlaps(dst, PyArray_SIZE(parts[i]),
                            (const double *)PyArray_DATA(parts[j]), PyArray_SIZE(parts[j]))) {
                PyErr_Format(PyExc_ValueError, "%s: the arrays of out must not share memory",
                             f->name);
                goto done;
            }
        }
        src = (const double *)PyArray_DATA((PyArrayObject *)whole) + offset;
        for (b = 0; b < n; ++b) {
            memcpy(dst + b * sizes[i], src + b * total, (size_t)sizes[i] * sizeof(double));
        }
        offset += sizes[i];
    }
    result = PyTuple_New(n_out);
    if (result != NULL) {
        for (i = 0; i < n_out; ++i) {
            PyTuple_SET_ITEM(result, i, (PyObject *)parts[i]); /* steals */
            parts[i] = NULL;
        }
    }
done:
    for (i = 0; i < n_out; ++i) {
        Py_XDECREF(parts[i]);
    }
    Py_DECREF(whole);
    return result;
}

#endif /* KG_OUTPUTS_H */
