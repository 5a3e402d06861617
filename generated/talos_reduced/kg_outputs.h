/*
 * kg_outputs.h: functions with several outputs (the derivatives) in a kanegen extension.
 * Plain C (C99), copied into a generated package beside kg_extension.h only when one of
 * its functions has several outputs; include after kg_extension.h.
 *
 * Such a function's entry point (kg_dispatch_outputs) parses its arguments as every
 * function does (kg_parse_call: inputs, batches, runtime parameters, threads=), then
 * evaluates each state straight into the arrays it returns: a tuple of n_out float64
 * arrays of shapes batch + shape_k (no packed intermediate, no copy). out= is a tuple of
 * n_out C-contiguous, aligned, writable float64 arrays of those shapes, sharing memory
 * neither with each other nor with an input (the rule of single-output functions and of
 * the numpy backend); they are filled in place and returned. A batch of more than
 * KG_GIL_THRESHOLD states runs with the GIL released, one of 2 KG_THREAD_MIN states or
 * more in contiguous chunks on `threads` threads; every state runs the same scalar code,
 * so the results do not depend on the thread count or on how states are batched.
 */
#ifndef KG_OUTPUTS_H
#define KG_OUTPUTS_H

#ifndef KG_EXTENSION_H
#error "include kg_extension.h before kg_outputs.h"
#endif

/* Most outputs of one function. */
#define KG_MAX_OUT 8

/* One state: inputs x[0..n_in), outputs o[0..n_out). */
typedef void (*kg_state_fn)(const double *const *x, double *const *o);

/* `given` (borrowed; NULL: a new array) checked as output k of shape dims[0..nd) and
   returned as a new reference, NULL with an exception set. */
static PyArrayObject *
kg_output_target(const kg_func *f, const kg_call *c, PyObject *given, int nd,
                 const npy_intp *dims)
{
    PyArrayObject *o;
    int i;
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
    i = kg_overlapped_input(f, c, (const double *)PyArray_DATA(o), PyArray_SIZE(o));
    if (i >= 0) {
        PyErr_Format(PyExc_ValueError, "%s: out must not share memory with input %s",
                     f->name, f->in_names[i]);
        return NULL;
    }
    Py_INCREF(given);
    return o;
}

/* States [start, stop) of one call, each through `one`. */
typedef struct {
    const kg_func *f;
    kg_state_fn one;
    int n_out;
    const npy_intp *sizes;        /* core size of each output */
    const double *const *base;
    const npy_intp *step;
    double *const *outs;          /* each output's data */
    npy_intp start, stop;
} kg_outputs_job;

static void *
kg_run_outputs_job(void *arg)
{
    const kg_outputs_job *job = (const kg_outputs_job *)arg;
    const double *x[KG_MAX_IN];
    double *o[KG_MAX_OUT];
    npy_intp b;
    int i;
    for (i = 0; i < job->f->n_in; ++i) {
        x[i] = job->base[i] + job->start * job->step[i];
    }
    for (i = 0; i < job->n_out; ++i) {
        o[i] = job->outs[i] + job->start * job->sizes[i];
    }
    for (b = job->start; b < job->stop; ++b) {
        job->one(x, o);
        for (i = 0; i < job->f->n_in; ++i) {
            x[i] += job->step[i];
        }
        for (i = 0; i < job->n_out; ++i) {
            o[i] += job->sizes[i];
        }
    }
    return NULL;
}

/* Evaluate n states into outs (GIL released by the caller when threads may start);
   chunks of whole 8-state groups (whole cache lines of every output), threads as
   kg_run_batch counts them. */
static void
kg_run_outputs(const kg_func *f, kg_state_fn one, int n_out, const npy_intp *sizes,
               const double *const *base, const npy_intp *step, npy_intp n,
               double *const *outs, int threads)
{
    kg_outputs_job jobs[KG_MAX_THREADS];
    pthread_t ids[KG_MAX_THREADS];
    int started[KG_MAX_THREADS];
    npy_intp per;
    int t, count = 1;

    if (n >= 2 * KG_THREAD_MIN) {
        count = threads > 0 ? threads : kg_default_threads();
        if (count > n / KG_THREAD_MIN) {
            count = (int)(n / KG_THREAD_MIN);
        }
        if (count > KG_MAX_THREADS) {
            count = KG_MAX_THREADS;
        }
    }
    per = ((n + count - 1) / count + 7) / 8 * 8;
    for (t = 0; t < count; ++t) {
        npy_intp start = t * per, stop = (t + 1) * per;
        jobs[t].f = f;
        jobs[t].one = one;
        jobs[t].n_out = n_out;
        jobs[t].sizes = sizes;
        jobs[t].base = base;
        jobs[t].step = step;
        jobs[t].outs = outs;
        jobs[t].start = start < n ? start : n;
        jobs[t].stop = stop < n ? stop : n;
        started[t] = 0;
    }
    for (t = 1; t < count; ++t) {
        if (jobs[t].start < jobs[t].stop) {
            started[t] = pthread_create(&ids[t], NULL, kg_run_outputs_job, &jobs[t]) == 0;
        }
    }
    kg_run_outputs_job(&jobs[0]);
    for (t = 1; t < count; ++t) {
        if (started[t]) {
            pthread_join(ids[t], NULL);
        }
        else if (jobs[t].start < jobs[t].stop) {
            kg_run_outputs_job(&jobs[t]);   /* no thread: run it here */
        }
    }
}

/* The entry point of descriptor f with n_out outputs (ranks ndim, shapes concatenated
   in shapes, sizes), one state evaluated by `one`. */
static PyObject *
kg_dispatch_outputs(const kg_func *f, kg_state_fn one, int n_out, const int *ndim,
                    const npy_intp *shapes, const npy_intp *sizes, PyObject *const *args,
                    Py_ssize_t nargs, PyObject *kwnames)
{
    kg_call c;
    PyArrayObject *parts[KG_MAX_OUT];
    double *outs[KG_MAX_OUT];
    PyObject *result = NULL, *out_obj;
    npy_intp dims[NPY_MAXDIMS];
    const npy_intp *shape = shapes;
    int i, j;

    if (n_out > KG_MAX_OUT) {
        PyErr_Format(PyExc_SystemError, "%s: more than %d outputs", f->name, KG_MAX_OUT);
        return NULL;
    }
    if (kg_parse_call(f, args, nargs, kwnames, &c) < 0) {
        return NULL;
    }
    out_obj = c.out_obj;
    for (i = 0; i < n_out; ++i) {
        parts[i] = NULL;
    }
    if (out_obj != NULL && (!PyTuple_Check(out_obj) || PyTuple_GET_SIZE(out_obj) != n_out)) {
        PyErr_Format(PyExc_TypeError, "%s: out must be a tuple of %d arrays, got %.200s",
                     f->name, n_out, Py_TYPE(out_obj)->tp_name);
        goto done;
    }
    for (j = 0; j < c.batch_nd; ++j) {
        dims[j] = c.batch[j];
    }
    for (i = 0; i < n_out; shape += ndim[i], ++i) {
        if (c.batch_nd + ndim[i] > NPY_MAXDIMS) {
            PyErr_Format(PyExc_ValueError, "%s: result would have %d dimensions (maximum %d)",
                         f->name, c.batch_nd + ndim[i], (int)NPY_MAXDIMS);
            goto done;
        }
        for (j = 0; j < ndim[i]; ++j) {
            dims[c.batch_nd + j] = shape[j];
        }
        parts[i] = kg_output_target(f, &c, out_obj ? PyTuple_GET_ITEM(out_obj, i) : NULL,
                                    c.batch_nd + ndim[i], dims);
        if (parts[i] == NULL) {
            goto done;
        }
        outs[i] = (double *)PyArray_DATA(parts[i]);
        for (j = 0; out_obj != NULL && j < i; ++j) {
            if (kg_overlaps(outs[i], PyArray_SIZE(parts[i]), outs[j],
                            PyArray_SIZE(parts[j]))) {
                PyErr_Format(PyExc_ValueError, "%s: the arrays of out must not share memory",
                             f->name);
                goto done;
            }
        }
    }
    if (c.n > KG_GIL_THRESHOLD) {
        Py_BEGIN_ALLOW_THREADS
        kg_run_outputs(f, one, n_out, sizes, c.base, c.step, c.n, outs, c.threads);
        Py_END_ALLOW_THREADS
    }
    else if (c.n == 1) {   /* one state: no job */
        one(c.base, outs);
    }
    else if (c.n > 0) {
        kg_run_outputs(f, one, n_out, sizes, c.base, c.step, c.n, outs, 1);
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
    kg_release_call(f, &c);
    return result;
}

#endif /* KG_OUTPUTS_H */
