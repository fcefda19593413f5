/* harness.aircraft._frame: optional C fast paths of the aircraft side of a card's flight,
 * the per-frame arithmetic on small vectors that numpy calls cost more than they compute.
 *
 * The Python code stays the definition; each function here is a tested copy of it
 * (tests/test_frame_native.py): the same IEEE double operations in the same order, the same
 * libm calls as CPython's math module (sin, cos), on the same state:
 *
 * - sense: CardAircraft._sense (harness/flight/card_aircraft.py: the true frame plus the plan's
 *   bias and noise row) and SensorPath.apply (harness/aircraft/sensor_path.py: INS hold and
 *   FIFO, anti-aliasing filter, bus FIFO), stepping SensorPath.workspace and .counters in place;
 * - direction_cosines: disturbances._direction_cosines (the gust rotation's C_bn), written into
 *   GustRotation's buffer;
 * - set_each, call_each, sensor_frame: JSBSim's property calls of a frame (T2Sim._set_inputs,
 *   .surface_position_list and .frame; GustRotation's writes), the same callables called in
 *   the same order with the same floats, and the sensor frame's SI conversion and heading
 *   unwrap;
 * - all_finite, within_limits: limits.nonfinite's answer when every value is finite, and
 *   LimitCheck's expressions when every limit is met (the Python code finds what is not).
 *
 * A function declines (returns False, nothing changed) whenever the Python code could raise or
 * give a result this code does not reproduce: an argument of another type, shape or layout
 * than described, a row outside the arrays, a non-finite value (math.cos raises on an
 * infinite angle; which NaN payload survives an operation between two NaNs depends on operand
 * order in the machine code). The caller then runs the Python code.
 *
 * Build: -O2 -ffp-contract=off -fno-fast-math (no contraction of a * b + c into one FMA), and
 * no builtin sin/cos (GCC would otherwise merge sin(x) and cos(x) into one sincos call).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define MAX_FIELDS 64

/* the counters' slots (harness/aircraft/sensor_path.py, _K ... _M) */
enum { C_K, C_INS_K, C_BUS_K, C_INS_HOLD, C_INS_FRAMES, C_BUS_FRAMES, C_TIME, C_N, C_M,
       C_ATT };

/* A C-contiguous buffer of 8-byte items of format `fmt` ('d': double, 'q': int64, which
 * numpy exports as 'l' where long is 64 bits), writable if asked; 0 on success, -1 (no
 * exception) if obj is not one. */
static int
get_buffer(PyObject *obj, Py_buffer *view, char fmt, int writable)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Clear();
        return -1;
    }
    const char *f = view->format ? view->format : "B";
    if (*f == '<' || *f == '=' || *f == '@')
        f++;
    int same = f[0] == fmt || (fmt == 'q' && f[0] == 'l' && sizeof(long) == 8);
    if (view->itemsize != 8 || !same || f[1] != '\0') {
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* INS hold and FIFO, filter, bus FIFO on y (n,): SensorPath.apply, written to out (n,).
 * ws and c are SensorPath.workspace and .counters, checked by the caller. */
static void
apply_path(const double *y, double *ws, int64_t *c, double *out)
{
    const int64_t n = c[C_N], m = c[C_M];
    const int64_t ins_frames = c[C_INS_FRAMES], bus_frames = c[C_BUS_FRAMES];
    const int64_t rows_i = ins_frames > 0 ? ins_frames : 1;
    const int64_t rows_b = bus_frames > 0 ? bus_frames : 1;
    const int64_t *att = c + C_ATT;
    double *state = ws, *held = ws + n, *ins_fifo = held + m;
    double *bus_fifo = ins_fifo + rows_i * m, *a = bus_fifo + rows_b * n, *b = a + n;
    double from_ins[MAX_FIELDS];
    int64_t i, k = c[C_K];

    if (k % c[C_INS_HOLD] == 0)                     /* the INS samples at 50 Hz */
        for (i = 0; i < m; i++)
            held[i] = y[att[i]];
    c[C_K] = k + 1;
    for (i = 0; i < n; i++) {                       /* s *= a; s += b * y */
        double by = b[i] * y[i];
        state[i] = state[i] * a[i];
        state[i] = state[i] + by;
    }
    if (ins_frames == 0) {
        memcpy(from_ins, held, (size_t)m * sizeof(double));
    } else {
        double *slot = ins_fifo + c[C_INS_K] * m;
        memcpy(from_ins, slot, (size_t)m * sizeof(double));
        memcpy(slot, held, (size_t)m * sizeof(double));
        c[C_INS_K] = (c[C_INS_K] + 1) % ins_frames;
    }
    for (i = 0; i < m; i++)
        state[att[i]] = from_ins[i];
    if (bus_frames == 0) {
        memcpy(out, state, (size_t)n * sizeof(double));
    } else {
        double *slot = bus_fifo + c[C_BUS_K] * n;
        memcpy(out, slot, (size_t)n * sizeof(double));
        memcpy(slot, state, (size_t)n * sizeof(double));
        c[C_BUS_K] = (c[C_BUS_K] + 1) % bus_frames;
    }
    if (c[C_TIME] >= 0)
        out[c[C_TIME]] = y[c[C_TIME]];              /* the frame's time stamp stays */
}

/* The counters and workspace describe a path on n fields (the layout above). */
static int
path_is_valid(const Py_buffer *ws, const Py_buffer *cv, Py_ssize_t n)
{
    const int64_t *c = (const int64_t *)cv->buf;
    Py_ssize_t len = cv->len / 8, i;
    if (len < C_ATT || c[C_N] != n || c[C_M] < 0 || c[C_M] > n || len != C_ATT + c[C_M])
        return 0;
    if (c[C_INS_HOLD] <= 0 || c[C_INS_FRAMES] < 0 || c[C_BUS_FRAMES] < 0
        || c[C_K] < 0 || c[C_INS_K] < 0 || c[C_BUS_K] < 0 || c[C_TIME] < -1 || c[C_TIME] >= n)
        return 0;
    int64_t rows_i = c[C_INS_FRAMES] > 0 ? c[C_INS_FRAMES] : 1;
    int64_t rows_b = c[C_BUS_FRAMES] > 0 ? c[C_BUS_FRAMES] : 1;
    if (c[C_INS_K] >= rows_i || c[C_BUS_K] >= rows_b || rows_i > (1 << 20) || rows_b > (1 << 20))
        return 0;
    if (ws->len / 8 != n + c[C_M] + rows_i * c[C_M] + rows_b * n + 2 * n)
        return 0;
    for (i = 0; i < c[C_M]; i++)
        if (c[C_ATT + i] < 0 || c[C_ATT + i] >= n)
            return 0;
    return 1;
}

PyDoc_STRVAR(sense_doc,
"sense(frame, j, bias, noise, out, workspace, counters) -> bool\n\n"
"Row j of `out` (rows, n) = the true `frame` (a tuple of n floats) + `bias` (n,) + row j of\n"
"`noise` (rows, n), then through the sensor path whose state is `workspace`/`counters`\n"
"(SensorPath's; both None: no sensor path), stepped in place. False: declined, nothing\n"
"changed (run the Python code).");

static PyObject *
sense(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "sense() takes 7 arguments");
        return NULL;
    }
    PyObject *frame = args[0];
    if (!PyTuple_Check(frame))
        Py_RETURN_FALSE;
    Py_ssize_t n = PyTuple_GET_SIZE(frame), i;
    if (n == 0 || n > MAX_FIELDS)
        Py_RETURN_FALSE;
    double y[MAX_FIELDS], out_row[MAX_FIELDS];
    for (i = 0; i < n; i++) {
        PyObject *v = PyTuple_GET_ITEM(frame, i);
        if (!PyFloat_CheckExact(v))
            Py_RETURN_FALSE;
        y[i] = PyFloat_AS_DOUBLE(v);
        if (!isfinite(y[i]))
            Py_RETURN_FALSE;
    }
    Py_ssize_t j = PyLong_AsSsize_t(args[1]);
    if (j < 0) {
        PyErr_Clear();
        Py_RETURN_FALSE;
    }
    int with_path = args[5] != Py_None;
    if (!with_path && args[6] != Py_None)
        Py_RETURN_FALSE;
    Py_buffer bias, noise, out, ws, cv;
    int ok = 0, got = 0;
    if (get_buffer(args[2], &bias, 'd', 0) < 0)
        goto done;
    got = 1;
    if (get_buffer(args[3], &noise, 'd', 0) < 0)
        goto done;
    got = 2;
    if (get_buffer(args[4], &out, 'd', 1) < 0)
        goto done;
    got = 3;
    if (with_path) {
        if (get_buffer(args[5], &ws, 'd', 1) < 0)
            goto done;
        got = 4;
        if (get_buffer(args[6], &cv, 'q', 1) < 0)
            goto done;
        got = 5;
        if (!path_is_valid(&ws, &cv, n))
            goto done;
    }
    if (bias.len != n * 8 || noise.ndim != 2 || noise.shape[1] != n || j >= noise.shape[0]
        || out.ndim != 2 || out.shape[1] != n || j >= out.shape[0])
        goto done;
    const double *b = (const double *)bias.buf, *z = (const double *)noise.buf + j * n;
    for (i = 0; i < n; i++) {                       /* y = frame; y += bias; y += noise[j] */
        y[i] = y[i] + b[i];
        y[i] = y[i] + z[i];
    }
    double *row = (double *)out.buf + j * n;
    if (with_path) {
        apply_path(y, (double *)ws.buf, (int64_t *)cv.buf, out_row);
        memcpy(row, out_row, (size_t)n * sizeof(double));
    } else {
        memcpy(row, y, (size_t)n * sizeof(double));
    }
    ok = 1;
done:
    if (got >= 5) PyBuffer_Release(&cv);
    if (got >= 4) PyBuffer_Release(&ws);
    if (got >= 3) PyBuffer_Release(&out);
    if (got >= 2) PyBuffer_Release(&noise);
    if (got >= 1) PyBuffer_Release(&bias);
    return PyBool_FromLong(ok);
}

PyDoc_STRVAR(direction_cosines_doc,
"direction_cosines(out, phi, theta, psi) -> bool\n\n"
"The nine elements of C_bn (body <- NED) for the 3-2-1 Euler angles (rad, floats), row by\n"
"row, into `out` (9,) float64; False: declined (a non-finite angle, another type).");

static PyObject *
direction_cosines(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "direction_cosines() takes 4 arguments");
        return NULL;
    }
    double angle[3];
    for (int i = 0; i < 3; i++) {
        if (!PyFloat_CheckExact(args[1 + i]))
            Py_RETURN_FALSE;
        angle[i] = PyFloat_AS_DOUBLE(args[1 + i]);
        if (!isfinite(angle[i]))
            Py_RETURN_FALSE;
    }
    Py_buffer view;
    if (get_buffer(args[0], &view, 'd', 1) < 0)
        Py_RETURN_FALSE;
    if (view.len != 9 * 8) {
        PyBuffer_Release(&view);
        Py_RETURN_FALSE;
    }
    /* cf, sf = cos(phi), sin(phi); ct, st = ...theta; cp, sp = ...psi (math.cos, math.sin) */
    const double cf = cos(angle[0]), sf = sin(angle[0]);
    const double ct = cos(angle[1]), st = sin(angle[1]);
    const double cp = cos(angle[2]), sp = sin(angle[2]);
    double *c = (double *)view.buf;
    c[0] = ct * cp;
    c[1] = ct * sp;
    c[2] = -st;
    c[3] = sf * st * cp - cf * sp;
    c[4] = sf * st * sp + cf * cp;
    c[5] = sf * ct;
    c[6] = cf * st * cp + sf * sp;
    c[7] = cf * st * sp - sf * cp;
    c[8] = cf * ct;
    PyBuffer_Release(&view);
    Py_RETURN_TRUE;
}

/* ---- JSBSim's property calls of a frame, made from C (T2Sim._set_inputs, .frame,
 * .surface_position_list): the same callables in the same order with the same arguments,
 * without the interpreter's loop around each call. */

PyDoc_STRVAR(set_each_doc,
"set_each(setters, values[, divisor]) -> bool\n\n"
"setters[i](values[i]) (or values[i] / divisor, a float) for each i, in order: `setters` a\n"
"tuple of callables, `values` (n,) float64 C-contiguous with n = len(setters), each passed\n"
"as a float (as values.tolist() gives them). False: declined, nothing called; an exception\n"
"of a setter propagates.");

static PyObject *
set_each(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2 && nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "set_each() takes 2 or 3 arguments");
        return NULL;
    }
    PyObject *setters = args[0];
    if (!PyTuple_CheckExact(setters) || (nargs == 3 && !PyFloat_CheckExact(args[2])))
        Py_RETURN_FALSE;
    const int scaled = nargs == 3;
    const double divisor = scaled ? PyFloat_AS_DOUBLE(args[2]) : 1.0;
    if (scaled && divisor == 0.0)  /* Python's division by zero raises */
        Py_RETURN_FALSE;
    Py_buffer view;
    if (get_buffer(args[1], &view, 'd', 0) < 0)
        Py_RETURN_FALSE;
    Py_ssize_t n = PyTuple_GET_SIZE(setters), i;
    if (view.ndim != 1 || view.len != n * 8) {
        PyBuffer_Release(&view);
        Py_RETURN_FALSE;
    }
    const double *v = (const double *)view.buf;
    for (i = 0; i < n; i++) {
        PyObject *x = PyFloat_FromDouble(scaled ? v[i] / divisor : v[i]);
        if (x == NULL)
            break;
        PyObject *r = PyObject_Vectorcall(PyTuple_GET_ITEM(setters, i), &x, 1, NULL);
        Py_DECREF(x);
        if (r == NULL)
            break;
        Py_DECREF(r);
    }
    PyBuffer_Release(&view);
    if (i < n)
        return NULL;
    Py_RETURN_TRUE;
}

PyDoc_STRVAR(call_each_doc,
"call_each(getters) -> list\n\n"
"[get() for get in getters]: `getters` a tuple of callables.");

static PyObject *
call_each(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 1 || !PyTuple_CheckExact(args[0])) {
        PyErr_SetString(PyExc_TypeError, "call_each() takes a tuple of callables");
        return NULL;
    }
    PyObject *getters = args[0];
    Py_ssize_t n = PyTuple_GET_SIZE(getters), i;
    PyObject *out = PyList_New(n);
    if (out == NULL)
        return NULL;
    for (i = 0; i < n; i++) {
        PyObject *r = PyObject_Vectorcall(PyTuple_GET_ITEM(getters, i), NULL, 0, NULL);
        if (r == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        PyList_SET_ITEM(out, i, r);
    }
    return out;
}

/* the sensor properties' order (harness/aircraft/sim.py, _SENSOR_PROPS) */
enum { S_T, S_P, S_Q, S_R, S_ALPHA, S_BETA, S_VT, S_U, S_V, S_W, S_PHI, S_THETA, S_PSI,
       S_FX, S_FY, S_FZ, S_H, N_SENSOR };

PyDoc_STRVAR(sensor_frame_doc,
"sensor_frame(getters, mass, psi_prev, frame_type, ft, two_pi) -> frame | None\n\n"
"T2Sim.frame: the 17 sensor properties (`getters`, a tuple in _SENSOR_PROPS order) and the\n"
"mass (slug), psi unwrapped from psi_prev (a float or None), as a `frame_type` (a tuple\n"
"subclass: SensorFrame) in SI (ft: m per ft; two_pi: 2 pi). None: declined (a property\n"
"read as no float, a zero mass), run the Python code; an exception of a getter propagates.");

static PyObject *
sensor_frame(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "sensor_frame() takes 6 arguments");
        return NULL;
    }
    PyObject *getters = args[0], *psi_prev = args[2], *frame_type = args[3];
    if (!PyTuple_CheckExact(getters) || PyTuple_GET_SIZE(getters) != N_SENSOR
        || !PyType_Check(frame_type)
        || !PyType_IsSubtype((PyTypeObject *)frame_type, &PyTuple_Type)
        || !PyFloat_CheckExact(args[4]) || !PyFloat_CheckExact(args[5])
        || (psi_prev != Py_None && !PyFloat_CheckExact(psi_prev)))
        Py_RETURN_NONE;
    const double ft = PyFloat_AS_DOUBLE(args[4]), two_pi = PyFloat_AS_DOUBLE(args[5]);
    PyObject *item[N_SENSOR + 1];
    double x[N_SENSOR + 1];
    int i, got = 0, declined = 0;
    PyObject *result = NULL;
    for (i = 0; i <= N_SENSOR; i++) {  /* the 17 properties, then the mass */
        PyObject *get = i < N_SENSOR ? PyTuple_GET_ITEM(getters, i) : args[1];
        item[i] = PyObject_Vectorcall(get, NULL, 0, NULL);
        if (item[i] == NULL)
            goto done;
        got = i + 1;
        if (!PyFloat_CheckExact(item[i]))
            declined = 1;
        else
            x[i] = PyFloat_AS_DOUBLE(item[i]);
    }
    if (declined || x[N_SENSOR] == 0.0) {  /* Python's division by a zero mass raises */
        result = Py_None;
        Py_INCREF(result);
        goto done;
    }
    const double m = x[N_SENSOR];
    double psi = x[S_PSI];
    if (psi_prev != Py_None) {
        double prev = PyFloat_AS_DOUBLE(psi_prev);
        if (isfinite(prev - psi)) {
            /* round() is half to even, as rint in the default rounding mode; its int 0 has
             * no sign, so a -0.0 turns to +0.0 before it multiplies */
            double turns = rint((prev - psi) / two_pi);
            if (turns == 0.0)
                turns = 0.0;
            psi += two_pi * turns;
        }
    }
    double si[N_SENSOR];
    si[S_VT] = x[S_VT] * ft;
    si[S_U] = x[S_U] * ft;
    si[S_V] = x[S_V] * ft;
    si[S_W] = x[S_W] * ft;
    si[S_PSI] = psi;
    si[S_FX] = x[S_FX] / m * ft;
    si[S_FY] = x[S_FY] / m * ft;
    si[S_FZ] = x[S_FZ] / m * ft;
    si[S_H] = x[S_H] * ft;
    PyObject *values = PyTuple_New(N_SENSOR);
    if (values == NULL)
        goto done;
    for (i = 0; i < N_SENSOR; i++) {
        PyObject *v;
        switch (i) {
        case S_T: case S_P: case S_Q: case S_R: case S_ALPHA: case S_BETA: case S_PHI:
        case S_THETA:
            v = item[i];  /* as read */
            Py_INCREF(v);
            break;
        default:
            v = PyFloat_FromDouble(si[i]);
            if (v == NULL) {
                Py_DECREF(values);
                goto done;
            }
        }
        PyTuple_SET_ITEM(values, i, v);
    }
    /* tuple.__new__(frame_type, values), as a NamedTuple's _make */
    PyObject *pack = PyTuple_Pack(1, values);
    Py_DECREF(values);
    if (pack == NULL)
        goto done;
    result = PyTuple_Type.tp_new((PyTypeObject *)frame_type, pack, NULL);
    Py_DECREF(pack);
done:
    for (i = 0; i < got; i++)
        Py_DECREF(item[i]);
    return result;
}

PyDoc_STRVAR(all_finite_doc,
"all_finite(values) -> bool\n\n"
"True when `values` is a 1-D float64 C-contiguous buffer whose every value is finite;\n"
"False otherwise (a non-finite value, or another argument: run the Python check).");

static PyObject *
all_finite(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 1) {
        PyErr_SetString(PyExc_TypeError, "all_finite() takes 1 argument");
        return NULL;
    }
    Py_buffer view;
    if (get_buffer(args[0], &view, 'd', 0) < 0)
        Py_RETURN_FALSE;
    int ok = view.ndim == 1;
    const double *v = (const double *)view.buf;
    for (Py_ssize_t i = 0; ok && i < view.len / 8; i++)
        ok = isfinite(v[i]);
    PyBuffer_Release(&view);
    return PyBool_FromLong(ok);
}

PyDoc_STRVAR(within_limits_doc,
"within_limits(frame, bounds) -> bool\n\n"
"LimitCheck's expressions on a SensorFrame (a tuple of 17 floats in its field order):\n"
"True when every value is within its limit, as `LimitCheck.__call__` returning None without\n"
"asking Limits.check. `bounds`: LimitCheck.native_bounds, 13 floats (bank, alpha min and\n"
"max, load factor min and max, altitude min and max, p q r maxima; then deg, g0, ft). False:\n"
"a limit is exceeded, a value is NaN, or declined (run the Python check).");

static PyObject *
within_limits(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "within_limits() takes 2 arguments");
        return NULL;
    }
    PyObject *frame = args[0], *bounds = args[1];
    if (!PyTuple_Check(frame) || PyTuple_GET_SIZE(frame) != N_SENSOR
        || !PyTuple_CheckExact(bounds) || PyTuple_GET_SIZE(bounds) != 13)
        Py_RETURN_FALSE;
    double f[N_SENSOR], b[13];
    Py_ssize_t i;
    for (i = 0; i < N_SENSOR; i++) {
        PyObject *v = PyTuple_GET_ITEM(frame, i);
        if (!PyFloat_CheckExact(v))
            Py_RETURN_FALSE;
        f[i] = PyFloat_AS_DOUBLE(v);
    }
    for (i = 0; i < 13; i++) {
        PyObject *v = PyTuple_GET_ITEM(bounds, i);
        if (!PyFloat_CheckExact(v))
            Py_RETURN_FALSE;
        b[i] = PyFloat_AS_DOUBLE(v);
    }
    const double deg = b[10], g0 = b[11], ft = b[12];
    const double alpha = f[S_ALPHA] / deg, n = -f[S_FZ] / g0, h = f[S_H] / ft;
    int ok = fabs(f[S_PHI]) / deg <= b[0] && b[1] <= alpha && alpha <= b[2]
             && b[3] <= n && n <= b[4] && b[5] <= h && h <= b[6]
             && fabs(f[S_P]) / deg <= b[7] && fabs(f[S_Q]) / deg <= b[8]
             && fabs(f[S_R]) / deg <= b[9];
    return PyBool_FromLong(ok);
}

static PyMethodDef methods[] = {
    {"sense", (PyCFunction)(void (*)(void))sense, METH_FASTCALL, sense_doc},
    {"direction_cosines", (PyCFunction)(void (*)(void))direction_cosines, METH_FASTCALL,
     direction_cosines_doc},
    {"set_each", (PyCFunction)(void (*)(void))set_each, METH_FASTCALL, set_each_doc},
    {"call_each", (PyCFunction)(void (*)(void))call_each, METH_FASTCALL, call_each_doc},
    {"sensor_frame", (PyCFunction)(void (*)(void))sensor_frame, METH_FASTCALL,
     sensor_frame_doc},
    {"all_finite", (PyCFunction)(void (*)(void))all_finite, METH_FASTCALL, all_finite_doc},
    {"within_limits", (PyCFunction)(void (*)(void))within_limits, METH_FASTCALL,
     within_limits_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "_frame",
    "C fast paths of the aircraft side of a card flight (sense, direction_cosines, JSBSim's\n"
    "property calls, the finite and limit checks); the Python code is the definition, this\n"
    "module a tested copy of its per-frame work.",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC
PyInit__frame(void)
{
    return PyModule_Create(&module_def);
}
