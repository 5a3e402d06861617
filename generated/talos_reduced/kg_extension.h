/*
 * kg_extension.h: the fixed runtime of every kanegen CPython extension. Plain C99,
 * copied unchanged into each generated package; the generated <robot>_python.c
 * defines the per-function descriptors (kg_func) and includes this file.
 *
 * Define before including:
 *   KG_MAX_IN    largest number of inputs of any wrapped function (>= 1)
 *   KG_N_PARAMS  number of runtime parameters, the size of p (>= 1)
 *
 * Every Python entry point is a thin METH_FASTCALL | METH_KEYWORDS wrapper made by
 * KG_FUNCTION; all argument handling lives in kg_dispatch, driven by a static const
 * kg_func descriptor per function:
 *   - inputs: positional or keyword; any array-like that numpy converts to float64
 *     under the "safe" casting rule (so complex, object and string arrays are
 *     rejected), of shape (size,) or (..., size);
 *   - batches: inputs without a batch axis are shared, batched inputs must all have
 *     the same batch shape (no broadcasting of size-1 axes); result batch + core;
 *   - runtime parameters (when the function takes p, its last input):
 *     keyword-only, each by its name (a real number: converted like a 0-d input) or
 *     all at once as p, not both;
 *   - out=: a C-contiguous, aligned, writable float64 array of the result's shape,
 *     not overlapping an input;
 *   - errors name the function and the argument; a failed allocation while
 *     converting an input stays a MemoryError.
 */
#ifndef KG_EXTENSION_H
#define KG_EXTENSION_H

#define PY_SSIZE_T_CLEAN
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <Python.h>
#include <numpy/arrayobject.h>

#include <stdint.h>
#include <string.h>

#if !defined(KG_MAX_IN) || !defined(KG_N_PARAMS)
#error "define KG_MAX_IN and KG_N_PARAMS before including kg_extension.h"
#endif

/* Batches with more states than this run with the GIL released. */
#define KG_GIL_THRESHOLD 64
#define KG_STR_(x) #x
#define KG_STR(x) KG_STR_(x)

/* Batch loop: base pointers, per-input step (0 = shared), count, output. */
typedef void (*kg_loop_fn)(const double *const *base, const npy_intp *step,
                           npy_intp n, double *out, npy_intp out_step);

/* Static description of one wrapped function (never mutated). */
typedef struct {
    const char *name;             /* Python name, used in error messages */
    int n_in;                     /* number of inputs */
    int n_pos;                    /* how many of them may be positional */
    const char *const *in_names;  /* input names */
    const npy_intp *in_sizes;     /* core size of each input */
    int out_ndim;                 /* core output rank */
    const npy_intp *out_shape;    /* core output shape */
    npy_intp out_size;            /* product of out_shape */
    int default_index;            /* index of the keyword-only p, or -1 */
    const double *defaults;       /* its default value, or NULL */
    int n_param;                  /* parameters accepted by name (0: none) */
    const char *const *param_names; /* their names, the order of p */
    const char *keywords;         /* accepted keywords, for error messages */
} kg_func;

/* ------------------------------------------------------------------ */
/* Error helpers                                                       */
/* ------------------------------------------------------------------ */

static PyObject *
kg_shape_tuple(int nd, const npy_intp *dims)
{
    PyObject *t = PyTuple_New(nd);
    int i;
    if (t == NULL) {
        return NULL;
    }
    for (i = 0; i < nd; ++i) {
        PyObject *d = PyLong_FromSsize_t((Py_ssize_t)dims[i]);
        if (d == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, d);
    }
    return t;
}

static void
kg_input_shape_error(const kg_func *f, int i, PyArrayObject *a)
{
    PyObject *got = kg_shape_tuple(PyArray_NDIM(a), PyArray_DIMS(a));
    if (got == NULL) {
        return;
    }
    PyErr_Format(PyExc_ValueError,
                 "%s: %s must have shape (%zd,) or (..., %zd), got %R",
                 f->name, f->in_names[i], (Py_ssize_t)f->in_sizes[i],
                 (Py_ssize_t)f->in_sizes[i], got);
    Py_DECREF(got);
}

static void
kg_batch_error(const kg_func *f, int i, PyArrayObject *a, int j,
               int batch_nd, const npy_intp *batch)
{
    PyObject *got = kg_shape_tuple(PyArray_NDIM(a) - 1, PyArray_DIMS(a));
    PyObject *want = kg_shape_tuple(batch_nd, batch);
    if (got != NULL && want != NULL) {
        PyErr_Format(PyExc_ValueError,
                     "%s: batch shape of %s is %R but %s has batch shape %R "
                     "(batched inputs must share one batch shape)",
                     f->name, f->in_names[i], got, f->in_names[j], want);
    }
    Py_XDECREF(got);
    Py_XDECREF(want);
}

/* Make `cause` (stolen; may be NULL) the __cause__ of the pending exception. */
static void
kg_chain(PyObject *cause)
{
    PyObject *type, *value, *tb;
    if (cause == NULL) {
        return;
    }
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    if (value != NULL) {
        PyException_SetCause(value, cause); /* steals cause */
    }
    else {
        Py_DECREF(cause);
    }
    PyErr_Restore(type, value, tb);
}

/* Replace the pending exception (fetched as old_*) by one of type `type` with the
   message `format` % (name, arg, old message), chained to the old one. */
static void
kg_reraise(PyObject *type, PyObject *old_type, PyObject *old_value,
           PyObject *old_tb, const char *format, const char *name, const char *arg)
{
    PyErr_Format(type, format, name, arg, old_value);
    kg_chain(old_value);
    Py_XDECREF(old_type);
    Py_XDECREF(old_tb);
}

/* Re-raise the pending conversion error of input `arg`, prefixed with the function
   and argument: ValueError stays ValueError (e.g. ragged lists), MemoryError (a
   failed allocation) is left as it is, anything else becomes a TypeError. */
static void
kg_conversion_error(const kg_func *f, const char *arg)
{
    PyObject *type, *value, *tb;
    if (PyErr_ExceptionMatches(PyExc_MemoryError)) {
        return;
    }
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    if (value == NULL) {
        PyErr_Format(PyExc_TypeError,
                     "%s: %s could not be converted to a float64 array",
                     f->name, arg);
        Py_XDECREF(type);
        Py_XDECREF(tb);
        return;
    }
    kg_reraise(PyErr_GivenExceptionMatches(type, PyExc_ValueError)
                   ? PyExc_ValueError : PyExc_TypeError,
               type, value, tb, "%s: %s could not be converted to a float64 array: %S",
               f->name, arg);
}

/* A named parameter's value could not be converted: a TypeError saying what a
   parameter must be; MemoryError left as it is; other types (e.g. OverflowError
   for a huge int) kept, prefixed. */
static void
kg_param_error(const kg_func *f, int j, PyObject *obj)
{
    PyObject *type, *value, *tb;
    if (PyErr_ExceptionMatches(PyExc_MemoryError)) {
        return;
    }
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    if (value == NULL || PyErr_GivenExceptionMatches(type, PyExc_TypeError)) {
        Py_XDECREF(type);
        Py_XDECREF(tb);
        PyErr_Format(PyExc_TypeError,
                     "%s: parameter '%s' must be a real number (float or "
                     "int), got %.200s",
                     f->name, f->param_names[j], Py_TYPE(obj)->tp_name);
        kg_chain(value);
        return;
    }
    kg_reraise(type, type, value, tb,
               "%s: parameter '%s' could not be converted to a float: %S",
               f->name, f->param_names[j]);
}

/* `obj` as an aligned, C-contiguous float64 array (a new reference): its dtype is
   discovered as numpy.asarray(obj) does, then cast under numpy's "safe" rule, so
   complex, string and object data are refused whether given as arrays, lists or
   scalars (asking numpy for float64 directly would parse strings in lists and drop
   imaginary parts of numpy complex scalars). NULL with an exception on failure. */
static PyArrayObject *
kg_as_float64(PyObject *obj)
{
    PyArrayObject *found, *a;
    found = (PyArrayObject *)PyArray_FromAny(obj, NULL, 0, 0, 0, NULL);
    if (found == NULL) {
        return NULL;
    }
    if (!PyArray_CanCastSafely(PyArray_TYPE(found), NPY_DOUBLE)) {
        PyErr_Format(PyExc_TypeError,
                     "Cannot cast array data from %R to dtype('float64') "
                     "according to the rule 'safe'",
                     (PyObject *)PyArray_DESCR(found));
        Py_DECREF(found);
        return NULL;
    }
    a = (PyArrayObject *)PyArray_FROMANY((PyObject *)found, NPY_DOUBLE, 0, 0,
                                         NPY_ARRAY_IN_ARRAY);
    Py_DECREF(found);
    return a;
}

/* The value of named parameter j: a Python float or int as it is, anything else
   converted like an input (numpy's safe casting to float64: no complex, no
   strings, no objects: kg_as_float64) and required to be 0-dimensional. */
static int
kg_param_value(const kg_func *f, int j, PyObject *v, double *x)
{
    PyArrayObject *a;
    if (PyFloat_CheckExact(v)) {
        *x = PyFloat_AS_DOUBLE(v);
        return 0;
    }
    if (PyLong_CheckExact(v)) {
        *x = PyLong_AsDouble(v);
        if (*x == -1.0 && PyErr_Occurred()) {
            kg_param_error(f, j, v);
            return -1;
        }
        return 0;
    }
    a = kg_as_float64(v);
    if (a == NULL) {
        kg_param_error(f, j, v);
        return -1;
    }
    if (PyArray_NDIM(a) != 0) {
        Py_DECREF(a);
        PyErr_Format(PyExc_TypeError,
                     "%s: parameter '%s' must be a real number (float or "
                     "int), got %.200s",
                     f->name, f->param_names[j], Py_TYPE(v)->tp_name);
        return -1;
    }
    *x = *(const double *)PyArray_DATA(a);
    Py_DECREF(a);
    return 0;
}

/* ------------------------------------------------------------------ */
/* Generic argument handling and batch dispatch                        */
/* ------------------------------------------------------------------ */

/* Characters of a keyword name, NULL if it cannot match any ASCII name. */
static const char *
kg_key_chars(PyObject *key, Py_ssize_t *len)
{
    const char *s;
    if (!PyUnicode_Check(key)) {
        return NULL;
    }
    if (PyUnicode_IS_COMPACT_ASCII(key)) {
        /* nearly always: no call, no copy */
        *len = PyUnicode_GET_LENGTH(key);
        return (const char *)PyUnicode_DATA(key);
    }
    s = PyUnicode_AsUTF8AndSize(key, len);
    if (s == NULL) {
        PyErr_Clear(); /* e.g. lone surrogates: simply an unknown keyword */
    }
    return s;
}

/* Do the `len` characters at `s` equal the NUL-terminated `name`?  Stops
   at the end of `name` even if `s` holds a NUL. */
static int
kg_is_name(const char *s, Py_ssize_t len, const char *name)
{
    Py_ssize_t i;
    for (i = 0; i < len; ++i) {
        if (name[i] == '\0' || s[i] != name[i]) {
            return 0;
        }
    }
    return name[len] == '\0';
}

/* Does [a, a + na) overlap [b, b + nb)?  (sizes in doubles) */
static int
kg_overlaps(const double *a, npy_intp na, const double *b, npy_intp nb)
{
    uintptr_t a0 = (uintptr_t)a, b0 = (uintptr_t)b;
    uintptr_t a1 = a0 + (uintptr_t)na * sizeof(double);
    uintptr_t b1 = b0 + (uintptr_t)nb * sizeof(double);
    return na > 0 && nb > 0 && a0 < b1 && b0 < a1;
}


/* ------------------------------------------------------------------ */
/* Batches: SIMD lanes and threads (the simd helper's block)           */
/* ------------------------------------------------------------------ */
/*
 * A batch of n states runs in blocks of KG_SIMD_W states through the function's SIMD
 * variant (<robot>_simd.h) when the extension has one (KG_HAS_SIMD) and the build has
 * wide lanes (kg_simd.h: KG_SIMD_W > 1, KG_SIMD not 0): each block's inputs are
 * transposed into lanes (the inputs prefetched KG_PREFETCH_BLOCKS blocks ahead),
 * evaluated, and the lanes transposed back (8 x 8 or 4 x 4 tiles in registers) into an
 * L1 stage placed at out's offset in a cache line, so that each whole line of out leaves
 * by aligned vector stores, whatever out's alignment (kg_vlines, kg_simd.h; non-temporal
 * stores when the call's output is KG_STREAM_BYTES or more: there the output's memory
 * traffic, not the arithmetic, bounds M and C); the last block of a chunk is padded
 * with copies of its last state, whose lanes are dropped.
 * Otherwise (a descriptor without SIMD, or a call of fewer than KG_SIMD_W states, such
 * as the one state of a control loop's step, where padded lanes would cost W times the
 * work: 2.9 us instead of 0.5 for panda's FNTSM from Python) the scalar loop runs.
 *
 * Threads: with the GIL released, the batch is cut into `threads` contiguous chunks of
 * whole blocks, each a whole number of 4096-byte pages of `out` (threads= keyword;
 * default the CPUs the process may run on, sched_getaffinity; at most one chunk per
 * KG_THREAD_MIN states); the calling thread runs the first chunk, pthreads the others.
 * A state's result depends only on that state and on whether the call has at least
 * KG_SIMD_W states (lanes are independent; every state of such a call goes through the
 * SIMD variant), so results are bitwise identical for every thread count and every split
 * into batches of KG_SIMD_W states or more; the scalar code agrees to 1e-13.
 */
#ifndef KG_HAS_SIMD
#define KG_HAS_SIMD 0
#endif
#if KG_HAS_SIMD
#include "kg_simd.h"
#endif
#ifndef KG_SIMD_W
#define KG_SIMD_W 1
#endif
#include <pthread.h>
#include <sched.h>
#include <stdlib.h>
#include <unistd.h>

/* Fewest states per thread: below this, starting a thread costs more than it saves. */
#define KG_THREAD_MIN 2048
/* Most threads of one call. */
#define KG_MAX_THREADS 256
/* Inputs are prefetched this many blocks ahead (0: not). */
#ifndef KG_PREFETCH_BLOCKS
#define KG_PREFETCH_BLOCKS 2
#endif
/* Outputs of at least this many bytes (the whole call's) leave the SIMD lanes by
   non-temporal stores (kg_vlines): beyond the cache they halve the memory traffic
   (no write-allocate read); below, plain stores keep the result in cache. */
#ifndef KG_STREAM_BYTES
#define KG_STREAM_BYTES (16.0 * 1024 * 1024)
#endif

/* KG_SIMD_LANES(NAME, SFUNC, args...) defines kg_simd_NAME, which runs a chunk of a batch
   through the SIMD variant SFUNC (called with the same argument list as KG_FUNCTION's,
   x[i]: input i's lanes, o: the output's), or NULL without lanes; KG_FUNCTION_SIMD uses
   it. Each function gets its own copy of kg_simd_chunk, with its sizes as constants
   (the generic loop over runtime sizes cost panda's G a quarter of its time). */
struct kg_job_;
typedef int (*kg_simd_fn)(const struct kg_job_ *job);
#if KG_SIMD_W > 1
typedef void (*kg_lanes_fn)(const kg_vd *const *in, kg_vd *out);
#define KG_SIMD_LANES(NAME, SFUNC, ...)                                     \
    static void kg_lanes_##NAME(const kg_vd *const *x, kg_vd *o)            \
    {                                                                       \
        SFUNC(__VA_ARGS__);                                                 \
    }                                                                       \
    static int kg_simd_##NAME(const struct kg_job_ *job)                    \
    {                                                                       \
        return kg_simd_chunk(job, &kg_desc_##NAME, kg_lanes_##NAME);        \
    }
#define KG_SIMD_POINTER(NAME) kg_simd_##NAME
#else
#define KG_SIMD_LANES(NAME, SFUNC, ...)
#define KG_SIMD_POINTER(NAME) NULL
#endif

/* The CPUs this process may run on (at least 1). */
static int
kg_default_threads(void)
{
#if defined(CPU_COUNT) && defined(__linux__)
    cpu_set_t set;
    if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) {
        return CPU_COUNT(&set);
    }
#endif
#ifdef _SC_NPROCESSORS_ONLN
    {
        long cpus = sysconf(_SC_NPROCESSORS_ONLN);
        return cpus > 0 ? (int)(cpus < KG_MAX_THREADS ? cpus : KG_MAX_THREADS) : 1;
    }
#else
    return 1;
#endif
}

/* threads= : None (the default) or an int >= 1. 0 on success. */
static int
kg_threads_value(const kg_func *f, PyObject *v, int *threads)
{
    long value;
    if (v == NULL || v == Py_None) {
        *threads = 0;
        return 0;
    }
    if (!PyLong_Check(v) || PyBool_Check(v)) {
        PyErr_Format(PyExc_TypeError, "%s: threads must be an int >= 1 or None, got %.200s",
                     f->name, Py_TYPE(v)->tp_name);
        return -1;
    }
    value = PyLong_AsLong(v);
    if (value == -1 && PyErr_Occurred()) {
        return -1;
    }
    if (value < 1) {
        PyErr_Format(PyExc_ValueError, "%s: threads must be >= 1, got %ld", f->name, value);
        return -1;
    }
    *threads = value > KG_MAX_THREADS ? KG_MAX_THREADS : (int)value;
    return 0;
}

typedef struct kg_job_ {
    const kg_func *f;
    kg_loop_fn loop;
    kg_simd_fn simd;
    const double *const *base;
    const npy_intp *step;
    npy_intp start, stop;   /* states [start, stop) */
    double *out;
    int stream;             /* full blocks' rows to out by non-temporal stores */
    int failed;             /* 1: no memory for the lanes */
} kg_job;

#if KG_SIMD_W > 1
#if defined(__GNUC__)
#define KG_ALWAYS_INLINE inline __attribute__((always_inline))
#define KG_NOINLINE __attribute__((noinline))
#else
#define KG_ALWAYS_INLINE inline
#define KG_NOINLINE
#endif
/* The end of a run of whole blocks (next: the output after the last): the last block's
   lines when delayed (line, its `written` doubles in `last`), then the carry by plain
   stores; else the carry in `stage`. */
KG_NOINLINE static void
kg_vlines_drain(double *next, int delay, double *line, double *last, long written,
                long skip, int stream, double *stage, long carry)
{
    if (delay) {
        carry = kg_vlines(line, last, written, &skip, stream, last);
        stage = last;
    }
    kg_vlines_flush(next - carry, stage, carry, skip);
}

/* The cold parts of kg_simd_chunk, one copy for every function: the lanes' memory
   (inputs, output, two stages) with the shared inputs broadcast, and a partial block's
   rows to and from lanes. */
KG_NOINLINE static kg_vd *
kg_simd_setup(const kg_job *job, const kg_func *f, const kg_vd **in, kg_vd **o,
              double **stage)
{
    npy_intp total = f->out_size, k;
    size_t bytes, align;
    kg_vd *lanes, *cursor;
    int i;

    for (i = 0; i < f->n_in; ++i) {
        total += f->in_sizes[i];
    }
    /* then the stage of the block's output rows: a carry of less than a line, the
       block, and room to align it to a line */
    bytes = (size_t)total * sizeof(kg_vd)
            + 2 * (((size_t)(KG_SIMD_W * f->out_size) + 2 * KG_VLINE) * sizeof(double)
                   + KG_VLINE_BYTES);
    align = sizeof(kg_vd) > KG_VLINE_BYTES ? sizeof(kg_vd) : KG_VLINE_BYTES;
    lanes = (kg_vd *)aligned_alloc(align, (bytes + align - 1) / align * align);
    if (lanes == NULL) {
        return NULL;
    }
    cursor = lanes;
    for (i = 0; i < f->n_in; ++i) {
        in[i] = cursor;
        if (job->step[i] == 0) {   /* shared: broadcast once */
            for (k = 0; k < f->in_sizes[i]; ++k) {
                cursor[k] = kg_vset(job->base[i][k]);
            }
        }
        cursor += f->in_sizes[i];
    }
    *o = cursor;
    stage[0] = (double *)(((uintptr_t)(*o + f->out_size) + KG_VLINE_BYTES - 1)
                          / KG_VLINE_BYTES * KG_VLINE_BYTES);
    stage[1] = stage[0] + ((KG_SIMD_W * f->out_size + 2 * KG_VLINE + KG_VLINE - 1)
                           / KG_VLINE * KG_VLINE);
    return lanes;
}

/* A partial block of count < W states: rows (stride step) to lanes, the last state
   repeated in the unused lanes. */
KG_NOINLINE static void
kg_vload_partial(kg_vd *dst, const double *src, npy_intp step, npy_intp size, int count)
{
    npy_intp k;
    int l;
    for (k = 0; k < size; ++k) {
        for (l = 0; l < KG_SIMD_W; ++l) {
            dst[k][l] = src[(l < count ? l : count - 1) * step + k];
        }
    }
}

/* A partial block's output: the first count lanes of o to count rows of size doubles
   at dst. */
KG_NOINLINE static void
kg_vstore_partial(double *dst, const kg_vd *o, npy_intp size, int count)
{
    npy_intp k;
    int l;
    for (l = 0; l < count; ++l) {
        for (k = 0; k < size; ++k) {
            dst[l * size + k] = o[k][l];
        }
    }
}

/* States [start, stop) of job (function f) through the lanes of `evaluate`, KG_SIMD_W at a
   time; inlined into each function's kg_simd_NAME with f constant (its sizes unroll the
   whole blocks' loads and stores). The parts that run once per chunk or for the last
   partial block are the functions above, one copy for all: in each function's copy they
   cost general7's <robot>_python.c 1.4 of its 4.5 compile CPU s, and no measurable time. */
static KG_ALWAYS_INLINE int
kg_simd_chunk(const kg_job *job, const kg_func *f, kg_lanes_fn evaluate)
{
    const kg_vd *in[KG_MAX_IN];
    kg_vd *lanes, *o;
    double *stage[2], *next = NULL;   /* next: the output after the last whole block's */
    double *line = NULL;              /* delayed: the last block's first line of out, */
    long written = 0;                 /* and its doubles in stage[cur ^ 1] */
    int cur = 0;
    /* Blocks of two 8 x 8 tiles or more (M, C) write their lines after the next block's
       transposition (two stages), when the stores into the stage have left the store
       buffer; smaller ones at once (one stage), which measured faster for them. */
    const int delay = f->out_size >= 16;
    npy_intp b;
    long carry = 0, skip = 0, at;
    int i, count;

    lanes = kg_simd_setup(job, f, in, &o, stage);
    if (lanes == NULL) {
        return -1;
    }
    for (b = job->start; b < job->stop; b += KG_SIMD_W) {
        count = job->stop - b < KG_SIMD_W ? (int)(job->stop - b) : KG_SIMD_W;
        for (i = 0; i < f->n_in; ++i) {
            const npy_intp step = job->step[i];
            const double *src = job->base[i] + b * step;
            kg_vd *dst = (kg_vd *)in[i];
            if (step == 0) {
                continue;
            }
            if (count == KG_SIMD_W) {
                if (KG_PREFETCH_BLOCKS > 0) {
                    kg_vprefetch(src + KG_PREFETCH_BLOCKS * KG_SIMD_W * step,
                                 KG_SIMD_W * step);
                }
                kg_vload_rows(dst, src, (long)step, (long)f->in_sizes[i]);
                continue;
            }
            kg_vload_partial(dst, src, step, f->in_sizes[i], count);
        }
        evaluate(in, o);
        if (count == KG_SIMD_W) {   /* the block's rows are contiguous in out */
            double *dst = job->out + b * f->out_size;
            at = kg_vline_offset(dst);
            if (next == NULL) {   /* the run starts inside dst's line */
                carry = skip = at;
            }
            kg_vstore_rows(stage[cur] + at, (long)f->out_size, o, (long)f->out_size);
            if (!delay) {
                carry = kg_vlines(dst - at, stage[0], at + (long)(KG_SIMD_W * f->out_size),
                                  &skip, job->stream, stage[0]);
            }
            else {
                if (line != NULL) {   /* the previous block's lines, its carry here */
                    carry = kg_vlines(line, stage[cur ^ 1], written, &skip, job->stream,
                                      stage[cur]);
                }
                line = dst - at;
                written = at + (long)(KG_SIMD_W * f->out_size);
                cur ^= 1;
            }
            next = dst + KG_SIMD_W * f->out_size;
            continue;
        }
        if (next != NULL) {
            kg_vlines_drain(next, delay, line, stage[cur ^ 1], written, skip, job->stream,
                            stage[0], carry);
            next = line = NULL;
        }
        kg_vstore_partial(job->out + b * f->out_size, o, f->out_size, count);
    }
    if (next != NULL) {
        kg_vlines_drain(next, delay, line, stage[cur ^ 1], written, skip, job->stream,
                        stage[0], carry);
    }
    if (job->stream) {
        kg_vstream_fence();
    }
    free(lanes);
    return 0;
}
#endif

/* One chunk, by the SIMD variant when there is one, else the scalar loop. */
static void *
kg_run_job(void *arg)
{
    kg_job *job = (kg_job *)arg;
    const double *base[KG_MAX_IN];
    int i;
#if KG_SIMD_W > 1
    if (job->simd != NULL) {
        job->failed = job->simd(job) != 0;
        return NULL;
    }
#endif
    for (i = 0; i < job->f->n_in; ++i) {
        base[i] = job->base[i] + job->start * job->step[i];
    }
    job->loop(base, job->step, job->stop - job->start,
              job->out + job->start * job->f->out_size, job->f->out_size);
    return NULL;
}

/* Blocks of `size` doubles that make a whole number of 4096-byte pages (at most 512). */
static npy_intp
kg_page_blocks(npy_intp size)
{
    npy_intp bytes = size * (npy_intp)sizeof(double), granule = 1;
    while (granule < 512 && (granule * bytes) % 4096 != 0) {
        granule *= 2;
    }
    return granule;
}

/* Evaluate n states (GIL released by the caller when threads may start); `threads`
   0 means the default. -1 (no exception set) when memory for the lanes ran out. */
static int
kg_run_batch(const kg_func *f, kg_loop_fn loop, kg_simd_fn simd,
             const double *const *base, const npy_intp *step, npy_intp n, double *out,
             int threads)
{
    kg_job jobs[KG_MAX_THREADS];
    pthread_t ids[KG_MAX_THREADS];
    int started[KG_MAX_THREADS];
    npy_intp blocks, per, granule, width = 1;
    int t, count, stream, failed = 0;

#if KG_SIMD_W > 1
    if (!KG_HAS_SIMD) {
        simd = NULL;
    }
    if (n < KG_SIMD_W) {   /* fewer states than lanes: the scalar code, not 8x the work */
        simd = NULL;
    }
    if (simd != NULL) {
        width = KG_SIMD_W;
    }
#endif
    count = 1;
    if (n >= 2 * KG_THREAD_MIN) {
        count = threads > 0 ? threads : kg_default_threads();
        if (count > n / KG_THREAD_MIN) {
            count = (int)(n / KG_THREAD_MIN);
        }
        if (count > KG_MAX_THREADS) {
            count = KG_MAX_THREADS;
        }
    }
    blocks = (n + width - 1) / width;
    per = (blocks + count - 1) / count;
    if (count > 1) {   /* chunks of whole pages of out (relative to out) */
        granule = kg_page_blocks(width * f->out_size);
        per = (per + granule - 1) / granule * granule;
    }
    stream = (double)n * (double)f->out_size * sizeof(double) >= KG_STREAM_BYTES;
    for (t = 0; t < count; ++t) {
        npy_intp start = t * per * width, stop = (t + 1) * per * width;
        jobs[t].f = f;
        jobs[t].loop = loop;
        jobs[t].simd = simd;
        jobs[t].base = base;
        jobs[t].step = step;
        jobs[t].start = start < n ? start : n;
        jobs[t].stop = stop < n ? stop : n;
        jobs[t].out = out;
        jobs[t].stream = stream;
        jobs[t].failed = 0;
        started[t] = 0;
    }
    for (t = 1; t < count; ++t) {
        if (jobs[t].start < jobs[t].stop) {
            started[t] = pthread_create(&ids[t], NULL, kg_run_job, &jobs[t]) == 0;
        }
    }
    kg_run_job(&jobs[0]);
    for (t = 1; t < count; ++t) {
        if (started[t]) {
            pthread_join(ids[t], NULL);
        }
        else if (jobs[t].start < jobs[t].stop) {
            kg_run_job(&jobs[t]);   /* no thread: run it here */
        }
    }
    for (t = 0; t < count; ++t) {
        failed |= jobs[t].failed;
    }
    return failed ? -1 : 0;
}

/* The inputs of one call, as kg_parse_call leaves them: an owned converted array per
   input (NULL where p's default or named parameters are used), its data pointer and
   per-state step (0: shared), the batch shape (borrowed from an input's dims) and
   size, the borrowed out= object and threads=. base[] may point into p_local, so a
   kg_call is not copied. */
typedef struct {
    PyArrayObject *arr[KG_MAX_IN];
    const double *base[KG_MAX_IN];
    npy_intp step[KG_MAX_IN];
    double p_local[KG_N_PARAMS];     /* p built from named parameters */
    const npy_intp *batch;
    int batch_nd;
    npy_intp n;
    PyObject *out_obj;
    int threads;
} kg_call;

static void
kg_release_call(const kg_func *f, kg_call *c)
{
    int i;
    for (i = 0; i < f->n_in; ++i) {
        Py_XDECREF(c->arr[i]);
        c->arr[i] = NULL;
    }
}

/* Parse and convert the arguments of f into c (kg_func's rules). 0, or -1 with an
   exception set and nothing left to release. */
static int
kg_parse_call(const kg_func *f, PyObject *const *args, Py_ssize_t nargs,
              PyObject *kwnames, kg_call *c)
{
    PyObject *given[KG_MAX_IN];      /* borrowed */
    int named = 0;                   /* was any parameter given by name? */
    PyObject *threads_obj = NULL;    /* borrowed: threads= */
    int batch_src = -1, i, j;
    Py_ssize_t k, nkw = kwnames == NULL ? 0 : PyTuple_GET_SIZE(kwnames);

    c->batch = NULL;
    c->batch_nd = 0;
    c->n = 1;
    c->out_obj = NULL;
    c->threads = 0;
    for (i = 0; i < f->n_in; ++i) {
        c->arr[i] = NULL;
    }
    if (nargs > f->n_pos) {
        PyErr_Format(PyExc_TypeError,
                     "%s() takes at most %d positional argument%s (%zd given)%s",
                     f->name, f->n_pos, f->n_pos == 1 ? "" : "s", nargs,
                     f->default_index >= 0
                         ? "; p and the parameters are keyword-only" : "");
        return -1;
    }
    for (i = 0; i < f->n_in; ++i) {
        given[i] = i < nargs ? args[i] : NULL;
    }
    for (k = 0; k < nkw; ++k) {
        PyObject *key = PyTuple_GET_ITEM(kwnames, k);
        Py_ssize_t len = 0;
        const char *s = kg_key_chars(key, &len);
        if (s == NULL) {
            goto unknown;
        }
        if (kg_is_name(s, len, "out")) {
            c->out_obj = args[nargs + k];
            continue;
        }
        if (kg_is_name(s, len, "threads")) {
            threads_obj = args[nargs + k];
            continue;
        }
        for (j = 0; j < f->n_in; ++j) {
            if (kg_is_name(s, len, f->in_names[j])) {
                break;
            }
        }
        if (j < f->n_in) {
            if (given[j] != NULL) {
                PyErr_Format(PyExc_TypeError,
                             "%s() got multiple values for argument '%s'",
                             f->name, f->in_names[j]);
                return -1;
            }
            given[j] = args[nargs + k];
            continue;
        }
        for (j = 0; j < f->n_param; ++j) {
            if (kg_is_name(s, len, f->param_names[j])) {
                break;
            }
        }
        if (j < f->n_param) {
            PyObject *v = args[nargs + k];
            if (!named) {
                memcpy(c->p_local, f->defaults,
                       (size_t)f->n_param * sizeof(double));
                named = 1;
            }
            if (kg_param_value(f, j, v, &c->p_local[j]) < 0) {
                return -1;
            }
            continue;
        }
    unknown:
        PyErr_Format(PyExc_TypeError,
                     "%s() got an unexpected keyword argument '%S' "
                     "(accepted: %s)", f->name, key, f->keywords);
        return -1;
    }
    if (kg_threads_value(f, threads_obj, &c->threads) < 0) {
        return -1;
    }
    if (c->out_obj == Py_None) {
        c->out_obj = NULL;
    }
    if (named && given[f->default_index] != NULL &&
        given[f->default_index] != Py_None) {
        PyErr_Format(PyExc_TypeError,
                     "%s: give the parameters either as p or by name, "
                     "not both", f->name);
        return -1;
    }

    for (i = 0; i < f->n_in; ++i) {
        PyObject *obj = given[i];
        PyArrayObject *a;
        int nd;

        if (i == f->default_index && (obj == NULL || obj == Py_None)) {
            c->base[i] = named ? c->p_local : f->defaults;
            c->step[i] = 0;
            continue;
        }
        if (obj == NULL) {
            PyErr_Format(PyExc_TypeError,
                         "%s() missing required argument '%s' (pos %d)",
                         f->name, f->in_names[i], i + 1);
            goto fail;
        }
        if (PyArray_Check(obj) &&
            PyArray_TYPE((PyArrayObject *)obj) == NPY_DOUBLE &&
            PyArray_ISCARRAY_RO((PyArrayObject *)obj) &&
            PyArray_ISNOTSWAPPED((PyArrayObject *)obj)) {
            /* fast path: already an aligned C-contiguous float64 array */
            Py_INCREF(obj);
            a = (PyArrayObject *)obj;
        }
        else {
            a = kg_as_float64(obj);
            if (a == NULL) {
                kg_conversion_error(f, f->in_names[i]);
                goto fail;
            }
        }
        c->arr[i] = a;
        nd = PyArray_NDIM(a);
        if (nd < 1 || PyArray_DIM(a, nd - 1) != f->in_sizes[i]) {
            kg_input_shape_error(f, i, a);
            goto fail;
        }
        c->base[i] = (const double *)PyArray_DATA(a);
        if (nd == 1) {
            c->step[i] = 0;   /* shared across the batch */
            continue;
        }
        c->step[i] = f->in_sizes[i];
        if (batch_src < 0) {
            batch_src = i;
            c->batch_nd = nd - 1;
            c->batch = PyArray_DIMS(a);
        }
        else if (nd - 1 != c->batch_nd ||
                 memcmp(c->batch, PyArray_DIMS(a),
                        (size_t)c->batch_nd * sizeof(npy_intp)) != 0) {
            kg_batch_error(f, i, a, batch_src, c->batch_nd, c->batch);
            goto fail;
        }
    }
    for (j = 0; j < c->batch_nd; ++j) {
        c->n *= c->batch[j];
    }
    return 0;

fail:
    kg_release_call(f, c);
    return -1;
}

/* Input i of call c overlapping the n doubles at data, or -1. */
static int
kg_overlapped_input(const kg_func *f, const kg_call *c, const double *data, npy_intp n)
{
    int i;
    for (i = 0; i < f->n_in; ++i) {
        if (c->arr[i] != NULL &&
            kg_overlaps(data, n, c->base[i], PyArray_SIZE(c->arr[i]))) {
            return i;
        }
    }
    return -1;
}

static PyObject *
kg_dispatch(const kg_func *f, kg_loop_fn loop, kg_simd_fn simd, PyObject *const *args,
            Py_ssize_t nargs, PyObject *kwnames)
{
    kg_call c;
    npy_intp dims[NPY_MAXDIMS];
    int status = 0;
    PyArrayObject *out = NULL;       /* owned */
    int out_nd, i, j;
    npy_intp n;

    if (kg_parse_call(f, args, nargs, kwnames, &c) < 0) {
        return NULL;
    }
    n = c.n;
    out_nd = c.batch_nd + f->out_ndim;
    if (out_nd > NPY_MAXDIMS) {
        PyErr_Format(PyExc_ValueError,
                     "%s: result would have %d dimensions (maximum %d)",
                     f->name, out_nd, (int)NPY_MAXDIMS);
        goto fail;
    }
    for (j = 0; j < c.batch_nd; ++j) {
        dims[j] = c.batch[j];
    }
    for (j = 0; j < f->out_ndim; ++j) {
        dims[c.batch_nd + j] = f->out_shape[j];
    }

    if (c.out_obj != NULL) {
        PyObject *out_obj = c.out_obj;
        PyArrayObject *o;
        if (!PyArray_Check(out_obj)) {
            PyErr_Format(PyExc_TypeError,
                         "%s: out must be a numpy.ndarray, got %.200s",
                         f->name, Py_TYPE(out_obj)->tp_name);
            goto fail;
        }
        o = (PyArrayObject *)out_obj;
        if (PyArray_TYPE(o) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(o)) {
            PyErr_Format(PyExc_TypeError,
                         "%s: out must have dtype float64, got %R",
                         f->name, (PyObject *)PyArray_DESCR(o));
            goto fail;
        }
        if (PyArray_NDIM(o) != out_nd ||
            memcmp(PyArray_DIMS(o), dims,
                   (size_t)out_nd * sizeof(npy_intp)) != 0) {
            PyObject *want = kg_shape_tuple(out_nd, dims);
            PyObject *got = kg_shape_tuple(PyArray_NDIM(o), PyArray_DIMS(o));
            if (want != NULL && got != NULL) {
                PyErr_Format(PyExc_ValueError,
                             "%s: out must have shape %R, got %R",
                             f->name, want, got);
            }
            Py_XDECREF(want);
            Py_XDECREF(got);
            goto fail;
        }
        if (!PyArray_IS_C_CONTIGUOUS(o) || !PyArray_ISALIGNED(o)) {
            PyErr_Format(PyExc_ValueError,
                         "%s: out must be a C-contiguous, aligned array",
                         f->name);
            goto fail;
        }
        if (!PyArray_ISWRITEABLE(o)) {
            PyErr_Format(PyExc_ValueError, "%s: out must be writable",
                         f->name);
            goto fail;
        }
        i = kg_overlapped_input(f, &c, (const double *)PyArray_DATA(o), PyArray_SIZE(o));
        if (i >= 0) {
            PyErr_Format(PyExc_ValueError,
                         "%s: out must not share memory with input %s",
                         f->name, f->in_names[i]);
            goto fail;
        }
        Py_INCREF(out_obj);
        out = o;
    }
    else {
        out = (PyArrayObject *)PyArray_SimpleNew(out_nd, dims, NPY_DOUBLE);
        if (out == NULL) {
            goto fail;
        }
    }

    if (n > KG_GIL_THRESHOLD) {
        double *o = (double *)PyArray_DATA(out);
        Py_BEGIN_ALLOW_THREADS
        status = kg_run_batch(f, loop, simd, c.base, c.step, n, o, c.threads);
        Py_END_ALLOW_THREADS
    }
    else if (n > 0) {
        status = kg_run_batch(f, loop, simd, c.base, c.step, n, (double *)PyArray_DATA(out), 1);
    }
    if (status != 0) {
        PyErr_NoMemory();
        goto fail;
    }
    kg_release_call(f, &c);
    return (PyObject *)out;

fail:
    kg_release_call(f, &c);
    Py_XDECREF(out);
    return NULL;
}

/*
 * KG_FUNCTION(NAME, CFUNC, NIN, args...) defines the batch loop and the
 * Python entry point of one function.  `args` is the full argument list of
 * CFUNC written in terms of the loop variables x[0..NIN-1] and o.
 * KG_FUNCTION_SIMD(NAME, CFUNC, SFUNC, NIN, args...) does the same with the SIMD
 * variant SFUNC (called with the same `args`, on lanes) for batches.
 */
#define KG_LOOP_(NAME, CFUNC, NIN, ...)                                     \
    static void                                                             \
    kg_loop_##NAME(const double *const *base, const npy_intp *step,         \
                   npy_intp n, double *o, npy_intp out_step)                \
    {                                                                       \
        const double *x[KG_MAX_IN];                                         \
        npy_intp b;                                                         \
        int i;                                                              \
        for (i = 0; i < (NIN); ++i) {                                       \
            x[i] = base[i];                                                 \
        }                                                                   \
        for (b = 0; b < n; ++b) {                                           \
            CFUNC(__VA_ARGS__);                                             \
            for (i = 0; i < (NIN); ++i) {                                   \
                x[i] += step[i];                                            \
            }                                                               \
            o += out_step;                                                  \
        }                                                                   \
    }

#define KG_ENTRY_(NAME, SIMD)                                               \
    static PyObject *                                                       \
    kg_py_##NAME(PyObject *self, PyObject *const *args, Py_ssize_t nargs,   \
                 PyObject *kwnames)                                         \
    {                                                                       \
        (void)self;                                                         \
        return kg_dispatch(&kg_desc_##NAME, kg_loop_##NAME, SIMD, args,     \
                           nargs, kwnames);                                 \
    }

#define KG_FUNCTION(NAME, CFUNC, NIN, ...)                                  \
    KG_LOOP_(NAME, CFUNC, NIN, __VA_ARGS__)                                 \
    KG_ENTRY_(NAME, NULL)

#define KG_FUNCTION_SIMD(NAME, CFUNC, SFUNC, NIN, ...)                      \
    KG_LOOP_(NAME, CFUNC, NIN, __VA_ARGS__)                                 \
    KG_SIMD_LANES(NAME, SFUNC, __VA_ARGS__)                                 \
    KG_ENTRY_(NAME, KG_SIMD_POINTER(NAME))

/* Add PARAM_DEFAULTS (floats) and PARAM_NAMES (str) tuples of n entries. */
static int
kg_add_params(PyObject *module, Py_ssize_t n, const double *defaults,
              const char *const *names)
{
    PyObject *values = PyTuple_New(n);
    PyObject *keys = PyTuple_New(n);
    Py_ssize_t i;

    if (values == NULL || keys == NULL) {
        goto fail;
    }
    for (i = 0; i < n; ++i) {
        PyObject *v = PyFloat_FromDouble(defaults[i]);
        PyObject *s = PyUnicode_FromString(names[i]);
        if (v == NULL || s == NULL) {
            Py_XDECREF(v);
            Py_XDECREF(s);
            goto fail;
        }
        PyTuple_SET_ITEM(values, i, v);
        PyTuple_SET_ITEM(keys, i, s);
    }
    if (PyModule_AddObject(module, "PARAM_DEFAULTS", values) < 0) {
        goto fail;
    }
    values = NULL; /* stolen */
    if (PyModule_AddObject(module, "PARAM_NAMES", keys) < 0) {
        goto fail;
    }
    return 0;

fail:
    Py_XDECREF(values);
    Py_XDECREF(keys);
    return -1;
}

/* The module's exec slot: numpy, the parameter tuples, GIL_RELEASE_THRESHOLD. */
static int
kg_exec_module(PyObject *module, Py_ssize_t n, const double *defaults,
               const char *const *names)
{
    import_array1(-1);
    if (kg_add_params(module, n, defaults, names) < 0) {
        return -1;
    }
    if (PyModule_AddIntConstant(module, "SIMD_WIDTH", KG_HAS_SIMD ? KG_SIMD_W : 1) < 0) {
        return -1;
    }
    return PyModule_AddIntConstant(module, "GIL_RELEASE_THRESHOLD", KG_GIL_THRESHOLD);
}

#endif /* KG_EXTENSION_H */
