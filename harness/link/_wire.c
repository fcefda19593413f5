/* harness.link._wire: optional C fast path of the per-frame MAVLink 2 codec of the control link.
 *
 * The Python code stays the definition: harness/link/codec.py (encode_downlink_py,
 * decode_downlink, encode_uplink_py, decode_uplink) and harness/link/mavlink2.py
 * (Packer.pack_many, Parser.parse_exact). Every function here is a tested fast path of that
 * code: the same IEEE double operations in the same order, the same libm calls CPython's math
 * module and float ** make (sin, cos, asin, sqrt, pow; atan2 through CPython's m_atan2), the
 * same float32 packing (PyFloat_Pack4/PyFloat_Unpack4, as struct does), the same saturation of
 * integer fields and the same MAVLink 2 framing (trailing-zero payload truncation, CRC-16/
 * MCRF4XX + crc_extra). tests/test_link_codec.py checks byte and bit identity.
 *
 * Whenever the Python code would raise, or could give a result that depends on details this
 * code does not reproduce, a function returns None ("declines") and the caller runs the Python
 * code, which then decides (and raises or counts). It declines for: a signing key, a value of
 * an unexpected type/shape/range (non-int time, non-float64 arrays, ...), an infinite Euler
 * angle (math.sin raises), an altitude beyond float32 (struct raises) and a NaN among the
 * inputs that meet another variable operand in an arithmetic operation (Euler angles and
 * velocities on the downlink encoder, quaternion and NED velocity on the decoder): when two
 * NaNs with different payloads meet, which one survives depends on operand order in the
 * machine code. NaNs elsewhere (rates, accelerations, altitude, airspeed, angles of attack,
 * pilot commands, surfaces) are handled here, bit for bit.
 *
 * Message ids, CRC extras and struct layouts are passed in from the Python specs (pymavlink)
 * by init(); init refuses layouts other than the ones this code packs.
 *
 * Build: -O2 -ffp-contract=off -fno-fast-math, and no builtin sin/cos (GCC would otherwise
 * merge sin(x) and cos(x) into one sincos call).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#if PY_VERSION_HEX < 0x030B0000
#error "needs Python >= 3.11 (PyFloat_Pack4)"
#endif

enum { S_SENSOR, S_STATE, S_AOA, S_LPN, S_SAT, S_HAC, N_SPECS };

/* wire order of each payload, struct codes, arrays expanded */
static const char *const FORMATS[N_SPECS] = {
    "QfffffffffffffIB",          /* HIL_SENSOR */
    "QfffffffiiihhhHHhhh",       /* HIL_STATE_QUATERNION */
    "Qff",                       /* AOA_SSA */
    "Iffffff",                   /* LOCAL_POSITION_NED */
    "IffffffffBBB",              /* SET_ATTITUDE_TARGET */
    "QQffffffffffffffffB",       /* HIL_ACTUATOR_CONTROLS */
};
static const char *const NAMES[N_SPECS] = {
    "HIL_SENSOR", "HIL_STATE_QUATERNION", "AOA_SSA", "LOCAL_POSITION_NED",
    "SET_ATTITUDE_TARGET", "HIL_ACTUATOR_CONTROLS",
};

#define MAX_FIELDS 20
#define MAX_PAYLOAD 96
#define HEADER_LEN 10
#define CRC_LEN 2

typedef union {
    double d;
    uint64_t u; /* 'Q' */
    int64_t i;  /* other integer codes */
} val_t;

typedef struct {
    uint32_t msgid;
    uint8_t crc_extra;
    int size;
    PyObject *spec;  /* the mavlink2.MessageSpec */
    PyObject *key;   /* its msgid as a Python int */
} spec_t;

static spec_t specs[N_SPECS];
static int ready = 0;
static PyObject *downlink_frame_type, *uplink_frame_type, *np_empty;
static PyObject *int_17, *int_3, *int_16;
static PyObject *s_key, *s_system_id, *s_component_id, *s_seq, *s_messages, *s_stats, *s_accepted;
/* integer constants of the codec */
static int64_t c_lat, c_lon, c_ground_sys, c_ground_comp, c_pilot_type_mask, c_fields_updated,
    c_lockstep_flag, c_hil_mode;
/* float constants of the codec (the Python values, not recomputed) */
static double c_rad2deg, c_deg2rad, c_mg_per_ms2, c_position_xy;

/* ---------------------------------------------------------------- CRC-16/MCRF4XX (X.25) */

static inline uint16_t
crc_acc(uint16_t crc, uint8_t b)
{
    uint8_t t = b ^ (uint8_t)(crc & 0xFF);
    t ^= (uint8_t)(t << 4);
    return (uint16_t)((crc >> 8) ^ ((uint16_t)t << 8) ^ ((uint16_t)t << 3) ^ (t >> 4));
}

static uint16_t
crc_x25(const unsigned char *p, Py_ssize_t n, uint16_t crc)
{
    for (Py_ssize_t k = 0; k < n; k++)
        crc = crc_acc(crc, p[k]);
    return crc;
}

/* ---------------------------------------------------------------- payload (un)packing */

static inline void
put_le(unsigned char *p, uint64_t v, int n)
{
    for (int k = 0; k < n; k++)
        p[k] = (unsigned char)(v >> (8 * k));
}

static inline uint64_t
get_le(const unsigned char *p, int n)
{
    uint64_t v = 0;
    for (int k = 0; k < n; k++)
        v |= (uint64_t)p[k] << (8 * k);
    return v;
}

/* Payload in struct's little-endian layout. Floats as struct's 'f' (PyFloat_Pack4); with
 * `to_float32` each float first goes through a C float like codec._pack_saturating's
 * float(np.float32(v)). -1 with OverflowError set if a float does not fit. */
static int
pack_payload(const char *fmt, const val_t *v, unsigned char *out, int to_float32)
{
    for (; *fmt; fmt++, v++) {
        switch (*fmt) {
        case 'Q': put_le(out, v->u, 8); out += 8; break;
        case 'I': case 'i': put_le(out, (uint64_t)v->i, 4); out += 4; break;
        case 'H': case 'h': put_le(out, (uint64_t)v->i, 2); out += 2; break;
        case 'B': *out++ = (unsigned char)v->i; break;
        case 'f': {
            double x = v->d;
            if (to_float32)
                x = (double)(float)x;  /* beyond float32: +-inf (IEEE conversion) */
            if (PyFloat_Pack4(x, (char *)out, 1) < 0)
                return -1;
            out += 4;
            break;
        }
        }
    }
    return 0;
}

static void
unpack_payload(const char *fmt, const unsigned char *in, val_t *v)
{
    for (; *fmt; fmt++, v++) {
        switch (*fmt) {
        case 'Q': v->u = get_le(in, 8); in += 8; break;
        case 'I': v->i = (int64_t)get_le(in, 4); in += 4; break;
        case 'i': v->i = (int32_t)(uint32_t)get_le(in, 4); in += 4; break;
        case 'H': v->i = (int64_t)get_le(in, 2); in += 2; break;
        case 'h': v->i = (int16_t)(uint16_t)get_le(in, 2); in += 2; break;
        case 'B': v->i = *in++; break;
        case 'f': v->d = PyFloat_Unpack4((const char *)in, 1); in += 4; break;
        }
    }
}

/* One MAVLink 2 packet at p as Packer.pack_many makes it; returns its end, NULL on error.
 * A message with a float beyond float32 is packed with its floats through float32, as
 * codec._pack_saturating does. */
static unsigned char *
pack_message(unsigned char *p, int k, const val_t *v, int seq, int sysid, int compid)
{
    const spec_t *s = &specs[k];
    unsigned char *payload = p + HEADER_LEN;
    if (pack_payload(FORMATS[k], v, payload, 0) < 0) {
        if (!PyErr_ExceptionMatches(PyExc_OverflowError))
            return NULL;
        PyErr_Clear();
        if (pack_payload(FORMATS[k], v, payload, 1) < 0)
            return NULL;
    }
    int len = s->size;
    while (len > 1 && payload[len - 1] == 0)  /* rstrip(b"\0") or b"\0" */
        len--;
    p[0] = 0xFD;
    p[1] = (unsigned char)len;
    p[2] = 0;  /* incompat flags: unsigned */
    p[3] = 0;  /* compat flags */
    p[4] = (unsigned char)seq;
    p[5] = (unsigned char)sysid;
    p[6] = (unsigned char)compid;
    put_le(p + 7, s->msgid, 3);
    uint16_t crc = crc_acc(crc_x25(p + 1, HEADER_LEN - 1 + len, 0xFFFF), s->crc_extra);
    payload[len] = (unsigned char)(crc & 0xFF);
    payload[len + 1] = (unsigned char)(crc >> 8);
    return payload + len + CRC_LEN;
}

/* ---------------------------------------------------------------- argument helpers */

/* A small non-negative Python int attribute in [0, hi]; -1 (error possibly set) otherwise. */
static int
small_int_attr(PyObject *obj, PyObject *name, long hi, long *out)
{
    PyObject *v = PyObject_GetAttr(obj, name);
    if (v == NULL)
        return -1;
    int ok = PyLong_Check(v);
    long x = ok ? PyLong_AsLong(v) : -1;
    Py_DECREF(v);
    if (!ok || x < 0 || x > hi)
        return -1;
    *out = x;
    return 0;
}

/* (system id, component id, seq) of an unsigned Packer; -1 if it signs or looks unusual. */
static int
packer_state(PyObject *packer, long *sysid, long *compid, long *seq)
{
    PyObject *key = PyObject_GetAttr(packer, s_key);
    if (key == NULL)
        return -1;
    Py_DECREF(key);
    if (key != Py_None)
        return -1;
    if (small_int_attr(packer, s_system_id, 255, sysid) < 0
        || small_int_attr(packer, s_component_id, 255, compid) < 0
        || small_int_attr(packer, s_seq, 255, seq) < 0)
        return -1;
    return 0;
}

static int
set_seq(PyObject *packer, long seq)
{
    PyObject *v = PyLong_FromLong(seq & 0xFF);
    if (v == NULL)
        return -1;
    int r = PyObject_SetAttr(packer, s_seq, v);
    Py_DECREF(v);
    return r;
}

/* A frame time: a Python int in [0, 2^64) (struct 'Q'); -1 otherwise. */
static int
get_time(PyObject *obj, uint64_t *out)
{
    if (!PyLong_Check(obj))
        return -1;
    unsigned long long t = PyLong_AsUnsignedLongLong(obj);
    if (t == (unsigned long long)-1 && PyErr_Occurred())
        return -1;
    *out = (uint64_t)t;
    return 0;
}

/* n doubles from a 1-d C-contiguous float64 buffer of exactly n (`exact`) or >= n items. */
static int
get_doubles(PyObject *obj, double *out, Py_ssize_t n, int exact)
{
    Py_buffer view;
    if (PyObject_GetBuffer(obj, &view, PyBUF_FORMAT | PyBUF_C_CONTIGUOUS) < 0)
        return -1;
    int ok = view.ndim == 1 && view.itemsize == 8 && view.format != NULL
             && strcmp(view.format, "d") == 0
             && (exact ? view.shape[0] == n : view.shape[0] >= n);
    if (ok)
        memcpy(out, view.buf, (size_t)n * sizeof(double));
    PyBuffer_Release(&view);
    return ok ? 0 : -1;
}

/* A new float64 ndarray (np.empty) holding the n doubles. */
static PyObject *
new_array(PyObject *n_obj, const double *values, Py_ssize_t n)
{
    PyObject *arr = PyObject_CallOneArg(np_empty, n_obj);
    if (arr == NULL)
        return NULL;
    Py_buffer view;
    if (PyObject_GetBuffer(arr, &view, PyBUF_CONTIG | PyBUF_FORMAT) < 0) {
        Py_DECREF(arr);
        return NULL;
    }
    if (view.len != n * (Py_ssize_t)sizeof(double) || strcmp(view.format, "d") != 0) {
        PyBuffer_Release(&view);
        Py_DECREF(arr);
        PyErr_SetString(PyExc_RuntimeError, "_wire: np.empty did not give float64");
        return NULL;
    }
    memcpy(view.buf, values, (size_t)n * sizeof(double));
    PyBuffer_Release(&view);
    return arr;
}

/* An instance of a NamedTuple class from its items (tuple.__new__, as NamedTuple._make). */
static PyObject *
new_named(PyObject *type, PyObject *items)
{
    if (items == NULL)
        return NULL;
    PyObject *args = PyTuple_Pack(1, items);
    Py_DECREF(items);
    if (args == NULL)
        return NULL;
    PyObject *out = PyTuple_Type.tp_new((PyTypeObject *)type, args, NULL);
    Py_DECREF(args);
    return out;
}

/* ---------------------------------------------------------------- the codec's arithmetic */

/* codec._isa: ISA troposphere at h (clamped to -1..20 km). */
static void
isa(double h, double *pressure, double *rho, double *temp)
{
    if (h != h)
        h = 0.0;
    else if (h > 20000.0)
        h = 20000.0;
    else if (h < -1000.0)
        h = -1000.0;
    double t = 288.15 - 0.0065 * h;
    double p = 101325.0 * pow(t / 288.15, 5.255877);  /* float ** float calls pow() */
    *pressure = p;
    *rho = p / (287.05287 * t);
    *temp = t;
}

/* codec._int_field: round half even to an integer field, saturating (NaN -> 0). */
static inline int64_t
int_field(double x, int64_t lo, int64_t hi)
{
    if (x != x)
        return 0;
    if (x >= (double)hi)
        return hi;
    if (x <= (double)lo)
        return lo;
    return (int64_t)nearbyint(x);
}
#define I32(x) int_field((x), -2147483648LL, 2147483647LL)
#define I16(x) int_field((x), -32768, 32767)
#define U16(x) int_field((x), 0, 65535)

/* codec._rotation_body_to_ned */
static void
rotation(double qw, double qx, double qy, double qz, double *c)
{
    double xx = qx * qx, yy = qy * qy, zz = qz * qz, xy = qx * qy, xz = qx * qz, yz = qy * qz;
    double wx = qw * qx, wy = qw * qy, wz = qw * qz;
    c[0] = 1.0 - 2.0 * (yy + zz);
    c[1] = 2.0 * (xy - wz);
    c[2] = 2.0 * (xz + wy);
    c[3] = 2.0 * (xy + wz);
    c[4] = 1.0 - 2.0 * (xx + zz);
    c[5] = 2.0 * (yz - wx);
    c[6] = 2.0 * (xz - wy);
    c[7] = 2.0 * (yz + wx);
    c[8] = 1.0 - 2.0 * (xx + yy);
}

/* codec._normalized; -1 where Python would divide by zero. */
static int
normalized(double *q)
{
    double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (norm == 0.0)
        return -1;
    for (int k = 0; k < 4; k++)
        q[k] = q[k] / norm;
    return 0;
}

/* CPython's math.atan2 (Modules/mathmodule.c m_atan2) */
static double
m_atan2(double y, double x)
{
    if (isnan(x) || isnan(y))
        return Py_NAN;
    if (isinf(y)) {
        if (isinf(x)) {
            if (copysign(1., x) == 1.)
                return copysign(0.25 * Py_MATH_PI, y);
            else
                return copysign(0.75 * Py_MATH_PI, y);
        }
        return copysign(0.5 * Py_MATH_PI, y);
    }
    if (isinf(x) || y == 0.) {
        if (copysign(1., x) == 1.)
            return copysign(0., y);
        else
            return copysign(Py_MATH_PI, y);
    }
    return atan2(y, x);
}

/* ---------------------------------------------------------------- downlink encoder */

PyDoc_STRVAR(encode_downlink_doc,
"encode_downlink(packer, time_usec, y, pilot) -> bytes | None\n\n"
"codec.encode_downlink_py for an unsigned Packer (its seq is advanced), or None: use it.");

static PyObject *
w_encode_downlink(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "encode_downlink(packer, time_usec, y, pilot)");
        return NULL;
    }
    long sysid, compid, seq;
    uint64_t t;
    double y[17], pc[3];
    if (!ready || packer_state(args[0], &sysid, &compid, &seq) < 0 || get_time(args[1], &t) < 0
        || get_doubles(args[2], y, 17, 1) < 0 || get_doubles(args[3], pc, 3, 0) < 0)
        goto decline;
    double p = y[1], q = y[2], r = y[3], alpha = y[4], beta = y[5], vt = y[6];
    double u = y[7], v = y[8], w = y[9], phi = y[10], theta = y[11], psi = y[12];
    double ax = y[13], ay = y[14], az = y[15], h = y[16];
    if (isnan(phi) || isnan(theta) || isnan(psi) || isnan(u) || isnan(v) || isnan(w))
        goto decline;
    if (isinf(phi) || isinf(theta) || isinf(psi))  /* math.sin raises ValueError */
        goto decline;

    /* _euler_to_quaternion */
    double half = 0.5 * phi;
    double cr = cos(half), sr = sin(half);
    half = 0.5 * theta;
    double cp = cos(half), sp = sin(half);
    half = 0.5 * psi;
    double cy = cos(half), sy = sin(half);
    double crcp = cr * cp, srsp = sr * sp, srcp = sr * cp, crsp = cr * sp;
    double quat[4] = {crcp * cy + srsp * sy, srcp * cy - crsp * sy,
                      crsp * cy + srcp * sy, crcp * sy - srsp * cy};

    /* _F5.unpack(_F5.pack(h, *quat)) */
    char f4[4];
    if (PyFloat_Pack4(h, f4, 1) < 0)  /* OverflowError in Python too */
        goto decline;
    double h32 = PyFloat_Unpack4(f4, 1);
    double qn[4];
    for (int k = 0; k < 4; k++) {
        if (PyFloat_Pack4(quat[k], f4, 1) < 0)
            goto decline;
        qn[k] = PyFloat_Unpack4(f4, 1);
    }
    double pressure, rho, temp;
    isa(h32, &pressure, &rho, &temp);
    if (normalized(qn) < 0)
        goto decline;
    double c[9];
    rotation(qn[0], qn[1], qn[2], qn[3], c);
    double vn = c[0] * u + c[1] * v + c[2] * w;
    double ve = c[3] * u + c[4] * v + c[5] * w;
    double vd = c[6] * u + c[7] * v + c[8] * w;
    int64_t t_ms = (int64_t)((t / 1000) & 0xFFFFFFFFu);

    val_t m[5][MAX_FIELDS];
    val_t *f;
    f = m[0];  /* HIL_SENSOR */
    f[0].u = t;
    f[1].d = ax; f[2].d = ay; f[3].d = az; f[4].d = p; f[5].d = q; f[6].d = r;
    f[7].d = 0.0; f[8].d = 0.0; f[9].d = 0.0;
    f[10].d = pressure * 0.01;
    f[11].d = 0.005 * rho * vt * vt;
    f[12].d = h;
    f[13].d = temp - 273.15;
    f[14].i = c_fields_updated;
    f[15].i = 0;
    f = m[1];  /* HIL_STATE_QUATERNION */
    f[0].u = t;
    f[1].d = quat[0]; f[2].d = quat[1]; f[3].d = quat[2]; f[4].d = quat[3];
    f[5].d = p; f[6].d = q; f[7].d = r;
    f[8].i = c_lat; f[9].i = c_lon;
    f[10].i = I32(h * 1000.0);
    f[11].i = I16(vn * 100.0); f[12].i = I16(ve * 100.0); f[13].i = I16(vd * 100.0);
    f[14].i = U16(vt * sqrt(rho / 1.225) * 100.0);
    f[15].i = U16(vt * 100.0);
    f[16].i = I16(ax * c_mg_per_ms2); f[17].i = I16(ay * c_mg_per_ms2);
    f[18].i = I16(az * c_mg_per_ms2);
    f = m[2];  /* AOA_SSA */
    f[0].u = t;
    f[1].d = alpha * c_rad2deg; f[2].d = beta * c_rad2deg;
    f = m[3];  /* LOCAL_POSITION_NED */
    f[0].i = t_ms;
    f[1].d = c_position_xy; f[2].d = c_position_xy; f[3].d = -h;
    f[4].d = vn; f[5].d = ve; f[6].d = vd;
    f = m[4];  /* SET_ATTITUDE_TARGET */
    f[0].i = t_ms;
    f[1].d = 1.0; f[2].d = 0.0; f[3].d = 0.0; f[4].d = 0.0;
    f[5].d = pc[0]; f[6].d = pc[1]; f[7].d = pc[2]; f[8].d = 0.0;
    f[9].i = c_ground_sys; f[10].i = c_ground_comp; f[11].i = c_pilot_type_mask;

    unsigned char buf[5 * (HEADER_LEN + CRC_LEN + MAX_PAYLOAD)];
    unsigned char *end = buf;
    for (int k = 0; k < 5; k++) {
        end = pack_message(end, S_SENSOR + k, m[k], (int)((seq + k) & 0xFF), (int)sysid,
                           (int)compid);
        if (end == NULL)
            return NULL;
    }
    PyObject *out = PyBytes_FromStringAndSize((const char *)buf, end - buf);
    if (out != NULL && set_seq(args[0], seq + 5) < 0)
        Py_CLEAR(out);
    return out;
decline:
    PyErr_Clear();
    Py_RETURN_NONE;
}

/* ---------------------------------------------------------------- uplink encoder */

PyDoc_STRVAR(encode_uplink_doc,
"encode_uplink(packer, time_usec, surfaces) -> bytes | None\n\n"
"codec.encode_uplink_py for an unsigned Packer (its seq is advanced), or None: use it.");

static PyObject *
w_encode_uplink(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "encode_uplink(packer, time_usec, surfaces)");
        return NULL;
    }
    long sysid, compid, seq;
    uint64_t t;
    double s[16];
    if (!ready || packer_state(args[0], &sysid, &compid, &seq) < 0 || get_time(args[1], &t) < 0
        || get_doubles(args[2], s, 16, 1) < 0)
        goto decline;
    val_t f[MAX_FIELDS];
    f[0].u = t;
    f[1].u = (uint64_t)c_lockstep_flag;
    for (int k = 0; k < 16; k++)
        f[2 + k].d = s[k];
    f[18].i = c_hil_mode;
    unsigned char buf[HEADER_LEN + CRC_LEN + MAX_PAYLOAD];
    unsigned char *end = pack_message(buf, S_HAC, f, (int)seq, (int)sysid, (int)compid);
    if (end == NULL)
        return NULL;
    PyObject *out = PyBytes_FromStringAndSize((const char *)buf, end - buf);
    if (out != NULL && set_seq(args[0], seq + 1) < 0)
        Py_CLEAR(out);
    return out;
decline:
    PyErr_Clear();
    Py_RETURN_NONE;
}

/* ---------------------------------------------------------------- parsing */

/* Parser.parse_exact for specs[first .. first+count): 0 and the wire values, or -1. */
static int
parse_exact(PyObject *messages, const unsigned char *d, Py_ssize_t n, int first, int count,
            val_t (*vals)[MAX_FIELDS])
{
    Py_ssize_t i = 0;
    for (int k = 0; k < count; k++) {
        const spec_t *s = &specs[first + k];
        if (n - i < HEADER_LEN + CRC_LEN)
            return -1;
        int plen = d[i + 1];
        Py_ssize_t end = i + HEADER_LEN + plen;  /* where the CRC starts */
        if (end + CRC_LEN > n || d[i] != 0xFD || (d[i + 2] & 1)
            || (uint32_t)get_le(d + i + 7, 3) != s->msgid)
            return -1;
        PyObject *got = PyDict_GetItemWithError(messages, s->key);  /* borrowed */
        if (got != s->spec)
            return -1;
        uint16_t crc = crc_acc(crc_x25(d + i + 1, HEADER_LEN - 1 + plen, 0xFFFF), s->crc_extra);
        if (crc != (d[end] | d[end + 1] << 8))
            return -1;
        unsigned char payload[MAX_PAYLOAD];
        int size = s->size;
        if (plen >= size) {
            memcpy(payload, d + i + HEADER_LEN, (size_t)size);
        } else {  /* truncated trailing zeros restored */
            memcpy(payload, d + i + HEADER_LEN, (size_t)plen);
            memset(payload + plen, 0, (size_t)(size - plen));
        }
        unpack_payload(FORMATS[first + k], payload, vals[k]);
        i = end + CRC_LEN;
    }
    return i == n ? 0 : -1;
}

/* messages dict of an unsigned Parser, borrowed-like (new reference); NULL: decline. */
static PyObject *
parser_messages(PyObject *parser)
{
    PyObject *key = PyObject_GetAttr(parser, s_key);
    if (key == NULL)
        return NULL;
    Py_DECREF(key);
    if (key != Py_None)
        return NULL;
    PyObject *messages = PyObject_GetAttr(parser, s_messages);
    if (messages != NULL && !PyDict_CheckExact(messages))
        Py_CLEAR(messages);
    return messages;
}

/* parse_exact of `datagram` (any buffer) for an unsigned `parser`: 0 and the values, or -1. */
static int
parse_datagram(PyObject *parser, PyObject *datagram, int first, int count,
               val_t (*vals)[MAX_FIELDS])
{
    PyObject *messages = parser_messages(parser);
    if (messages == NULL)
        return -1;
    Py_buffer view;
    if (PyObject_GetBuffer(datagram, &view, PyBUF_SIMPLE) < 0) {
        Py_DECREF(messages);
        return -1;
    }
    int bad = parse_exact(messages, view.buf, view.len, first, count, vals);
    PyBuffer_Release(&view);
    Py_DECREF(messages);
    return bad;
}

/* parser.stats.accepted += n */
static int
count_accepted(PyObject *parser, long n)
{
    PyObject *stats = PyObject_GetAttr(parser, s_stats);
    if (stats == NULL)
        return -1;
    PyObject *old = PyObject_GetAttr(stats, s_accepted);
    PyObject *add = PyLong_FromLong(n);
    PyObject *sum = (old != NULL && add != NULL) ? PyNumber_Add(old, add) : NULL;
    int r = sum == NULL ? -1 : PyObject_SetAttr(stats, s_accepted, sum);
    Py_XDECREF(sum);
    Py_XDECREF(add);
    Py_XDECREF(old);
    Py_DECREF(stats);
    return r;
}

/* ---------------------------------------------------------------- downlink decoder */

PyDoc_STRVAR(decode_downlink_doc,
"decode_downlink(parser, datagram) -> DownlinkFrame | None\n\n"
"Parser.parse_exact(datagram, codec.DOWNLINK) + FrameAssembler.add_frame for a datagram of the\n"
"five messages of one frame (counted in parser.stats as parse_exact counts them), or None,\n"
"counting nothing: use the Python path.");

static PyObject *
w_decode_downlink(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "decode_downlink(parser, datagram)");
        return NULL;
    }
    if (!ready)
        Py_RETURN_NONE;
    val_t m[5][MAX_FIELDS];
    if (parse_datagram(args[0], args[1], S_SENSOR, 5, m))
        goto decline;
    const val_t *sensor = m[0], *state = m[1], *air = m[2], *vel = m[3], *pilot = m[4];
    uint64_t t = sensor[0].u;
    int64_t t_ms = (int64_t)((t / 1000) & 0xFFFFFFFFu);
    if (state[0].u != t || air[0].u != t || vel[0].i != t_ms || pilot[0].i != t_ms)
        goto decline;  /* parts of different frames: the assembler's business */
    double q[4] = {state[1].d, state[2].d, state[3].d, state[4].d};
    double vn = vel[4].d, ve = vel[5].d, vd = vel[6].d;
    if (isnan(q[0]) || isnan(q[1]) || isnan(q[2]) || isnan(q[3]) || isnan(vn) || isnan(ve)
        || isnan(vd))
        goto decline;

    /* codec.decode_downlink */
    double qbar_hpa = sensor[11].d, h = sensor[12].d;
    double pressure, rho, temp;
    isa(h, &pressure, &rho, &temp);
    double vt2 = 200.0 * qbar_hpa / rho;
    double vt = vt2 > 0.0 ? sqrt(vt2) : 0.0;
    if (normalized(q) < 0)
        goto decline;
    double qw = q[0], qx = q[1], qy = q[2], qz = q[3];
    double phi = m_atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy));
    double s = 2.0 * (qw * qy - qz * qx);
    double theta = asin(s <= -1.0 ? -1.0 : s < 1.0 ? s : 1.0);
    double psi = m_atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
    double c[9];
    rotation(qw, qx, qy, qz, c);
    double y[17] = {
        (double)t * 1e-6, sensor[4].d, sensor[5].d, sensor[6].d,
        air[1].d * c_deg2rad, air[2].d * c_deg2rad, vt,
        c[0] * vn + c[3] * ve + c[6] * vd, c[1] * vn + c[4] * ve + c[7] * vd,
        c[2] * vn + c[5] * ve + c[8] * vd,
        phi, theta, psi, sensor[1].d, sensor[2].d, sensor[3].d, h,
    };
    double rates[3] = {pilot[5].d, pilot[6].d, pilot[7].d};

    PyObject *time_obj = PyLong_FromUnsignedLongLong(t);
    PyObject *y_arr = time_obj ? new_array(int_17, y, 17) : NULL;
    PyObject *p_arr = y_arr ? new_array(int_3, rates, 3) : NULL;
    PyObject *frame = NULL;
    if (p_arr != NULL)
        frame = new_named(downlink_frame_type, PyTuple_Pack(3, time_obj, y_arr, p_arr));
    Py_XDECREF(time_obj);
    Py_XDECREF(y_arr);
    Py_XDECREF(p_arr);
    if (frame != NULL && count_accepted(args[0], 5) < 0)
        Py_CLEAR(frame);
    return frame;
decline:
    PyErr_Clear();
    Py_RETURN_NONE;
}

/* ---------------------------------------------------------------- uplink decoder */

PyDoc_STRVAR(decode_uplink_doc,
"decode_uplink(parser, datagram) -> UplinkFrame | None\n\n"
"codec.decode_uplink(Parser.parse_exact(datagram, (HIL_ACTUATOR_CONTROLS,))[0]) for a\n"
"datagram of exactly one such packet (counted in parser.stats), or None, counting nothing.");

static PyObject *
w_decode_uplink(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "decode_uplink(parser, datagram)");
        return NULL;
    }
    if (!ready)
        Py_RETURN_NONE;
    val_t m[1][MAX_FIELDS];
    if (parse_datagram(args[0], args[1], S_HAC, 1, m))
        goto decline;
    double s[16];
    for (int k = 0; k < 16; k++)
        s[k] = m[0][2 + k].d;
    PyObject *time_obj = PyLong_FromUnsignedLongLong(m[0][0].u);
    PyObject *arr = time_obj ? new_array(int_16, s, 16) : NULL;
    PyObject *frame = NULL;
    if (arr != NULL)
        frame = new_named(uplink_frame_type, PyTuple_Pack(2, time_obj, arr));
    Py_XDECREF(time_obj);
    Py_XDECREF(arr);
    if (frame != NULL && count_accepted(args[0], 1) < 0)
        Py_CLEAR(frame);
    return frame;
decline:
    PyErr_Clear();
    Py_RETURN_NONE;
}

/* ---------------------------------------------------------------- init */

/* struct format -> expanded codes ("<Q4ff" -> "Qffff"); -1 if too long or unsupported. */
static int
expand_format(const char *fmt, char *out, size_t cap)
{
    size_t n = 0;
    if (*fmt == '<')
        fmt++;
    while (*fmt) {
        long count = 1;
        if (*fmt >= '0' && *fmt <= '9') {
            count = 0;
            while (*fmt >= '0' && *fmt <= '9')
                count = count * 10 + (*fmt++ - '0');
        }
        if (!*fmt || !strchr("QIiHhBf", *fmt))
            return -1;
        for (long k = 0; k < count; k++) {
            if (n + 1 >= cap)
                return -1;
            out[n++] = *fmt;
        }
        fmt++;
    }
    out[n] = '\0';
    return 0;
}

static int
format_size(const char *fmt)
{
    int n = 0;
    for (; *fmt; fmt++)
        n += *fmt == 'Q' ? 8 : (*fmt == 'I' || *fmt == 'i' || *fmt == 'f') ? 4
             : (*fmt == 'H' || *fmt == 'h') ? 2 : 1;
    return n;
}

static int
long_item(PyObject *seq, Py_ssize_t k, int64_t *out)
{
    PyObject *v = PySequence_GetItem(seq, k);
    if (v == NULL)
        return -1;
    long long x = PyLong_AsLongLong(v);
    Py_DECREF(v);
    if (x == -1 && PyErr_Occurred())
        return -1;
    *out = x;
    return 0;
}

static int
double_item(PyObject *seq, Py_ssize_t k, double *out)
{
    PyObject *v = PySequence_GetItem(seq, k);
    if (v == NULL)
        return -1;
    double x = PyFloat_AsDouble(v);
    Py_DECREF(v);
    if (x == -1.0 && PyErr_Occurred())
        return -1;
    *out = x;
    return 0;
}

static int
init_spec(int k, PyObject *spec)
{
    PyObject *msgid = PyObject_GetAttrString(spec, "msgid");
    PyObject *crc_extra = msgid ? PyObject_GetAttrString(spec, "crc_extra") : NULL;
    PyObject *payload = crc_extra ? PyObject_GetAttrString(spec, "payload") : NULL;
    PyObject *fmt = payload ? PyObject_GetAttrString(payload, "format") : NULL;
    int r = -1;
    if (fmt == NULL)
        goto done;
    const char *fmt_s = PyUnicode_Check(fmt) ? PyUnicode_AsUTF8(fmt) : NULL;
    char expanded[64];
    if (fmt_s == NULL || expand_format(fmt_s, expanded, sizeof expanded) < 0
        || strcmp(expanded, FORMATS[k]) != 0) {
        PyErr_Format(PyExc_ValueError, "_wire: %s layout %R is not the one this code packs (%s)",
                     NAMES[k], fmt, FORMATS[k]);
        goto done;
    }
    long id = PyLong_AsLong(msgid), extra = PyLong_AsLong(crc_extra);
    if (PyErr_Occurred())
        goto done;
    if (id < 0 || id > 0xFFFFFF || extra < 0 || extra > 255) {
        PyErr_Format(PyExc_ValueError, "_wire: bad msgid/crc_extra of %s", NAMES[k]);
        goto done;
    }
    Py_XSETREF(specs[k].spec, Py_NewRef(spec));
    Py_XSETREF(specs[k].key, Py_NewRef(msgid));
    specs[k].msgid = (uint32_t)id;
    specs[k].crc_extra = (uint8_t)extra;
    specs[k].size = format_size(FORMATS[k]);
    r = 0;
done:
    Py_XDECREF(msgid);
    Py_XDECREF(crc_extra);
    Py_XDECREF(payload);
    Py_XDECREF(fmt);
    return r;
}

PyDoc_STRVAR(init_doc,
"init(specs, downlink_frame, uplink_frame, empty, ints, floats)\n\n"
"specs: the MessageSpecs of HIL_SENSOR, HIL_STATE_QUATERNION, AOA_SSA, LOCAL_POSITION_NED,\n"
"SET_ATTITUDE_TARGET, HIL_ACTUATOR_CONTROLS; downlink_frame/uplink_frame: the NamedTuple\n"
"classes to return; empty: numpy.empty; ints: (lat, lon, ground sysid, ground compid,\n"
"pilot type_mask, HIL_SENSOR fields_updated, lockstep flag, HIL mode); floats: (rad->deg,\n"
"deg->rad, mG per m/s^2, LOCAL_POSITION_NED x, y). Raises ValueError if a layout\n"
"is not the one this code packs.");

static PyObject *
w_init(PyObject *Py_UNUSED(module), PyObject *args)
{
    PyObject *spec_seq, *dl, *ul, *empty, *ints, *floats;
    if (!PyArg_ParseTuple(args, "OOOOOO:init", &spec_seq, &dl, &ul, &empty, &ints, &floats))
        return NULL;
    ready = 0;
    if (!PyType_Check(dl) || !PyType_IsSubtype((PyTypeObject *)dl, &PyTuple_Type)
        || !PyType_Check(ul) || !PyType_IsSubtype((PyTypeObject *)ul, &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "_wire.init: frame types must be NamedTuples");
        return NULL;
    }
    if (PySequence_Size(spec_seq) != N_SPECS) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "_wire.init: expected 6 message specs");
        return NULL;
    }
    for (int k = 0; k < N_SPECS; k++) {
        PyObject *spec = PySequence_GetItem(spec_seq, k);
        if (spec == NULL)
            return NULL;
        int r = init_spec(k, spec);
        Py_DECREF(spec);
        if (r < 0)
            return NULL;
    }
    int64_t *const int_out[] = {&c_lat, &c_lon, &c_ground_sys, &c_ground_comp,
                                &c_pilot_type_mask, &c_fields_updated, &c_lockstep_flag,
                                &c_hil_mode};
    double *const float_out[] = {&c_rad2deg, &c_deg2rad, &c_mg_per_ms2, &c_position_xy};
    if (PySequence_Size(ints) != 8 || PySequence_Size(floats) != 4) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "_wire.init: expected 8 ints and 4 floats");
        return NULL;
    }
    for (int k = 0; k < 8; k++)
        if (long_item(ints, k, int_out[k]) < 0)
            return NULL;
    for (int k = 0; k < 4; k++)
        if (double_item(floats, k, float_out[k]) < 0)
            return NULL;
    Py_XSETREF(downlink_frame_type, Py_NewRef(dl));
    Py_XSETREF(uplink_frame_type, Py_NewRef(ul));
    Py_XSETREF(np_empty, Py_NewRef(empty));
    ready = 1;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"init", w_init, METH_VARARGS, init_doc},
    {"encode_downlink", (PyCFunction)(void (*)(void))w_encode_downlink, METH_FASTCALL,
     encode_downlink_doc},
    {"encode_uplink", (PyCFunction)(void (*)(void))w_encode_uplink, METH_FASTCALL,
     encode_uplink_doc},
    {"decode_downlink", (PyCFunction)(void (*)(void))w_decode_downlink, METH_FASTCALL,
     decode_downlink_doc},
    {"decode_uplink", (PyCFunction)(void (*)(void))w_decode_uplink, METH_FASTCALL,
     decode_uplink_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "_wire",
    "C fast path of harness.link.codec / mavlink2 (see codec.NATIVE); the Python code is the\n"
    "definition, this module is a tested copy of its per-frame work.",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC
PyInit__wire(void)
{
    PyObject *m = PyModule_Create(&module_def);
    if (m == NULL)
        return NULL;
    if (!(int_17 = PyLong_FromLong(17)) || !(int_3 = PyLong_FromLong(3))
        || !(int_16 = PyLong_FromLong(16))
        || !(s_key = PyUnicode_InternFromString("key"))
        || !(s_system_id = PyUnicode_InternFromString("system_id"))
        || !(s_component_id = PyUnicode_InternFromString("component_id"))
        || !(s_seq = PyUnicode_InternFromString("seq"))
        || !(s_messages = PyUnicode_InternFromString("messages"))
        || !(s_stats = PyUnicode_InternFromString("stats"))
        || !(s_accepted = PyUnicode_InternFromString("accepted"))) {
        Py_DECREF(m);
        return NULL;
    }
    PyObject *formats = PyDict_New();
    if (formats == NULL) {
        Py_DECREF(m);
        return NULL;
    }
    for (int k = 0; k < N_SPECS; k++) {
        PyObject *v = PyUnicode_FromString(FORMATS[k]);
        if (v == NULL || PyDict_SetItemString(formats, NAMES[k], v) < 0) {
            Py_XDECREF(v);
            Py_DECREF(formats);
            Py_DECREF(m);
            return NULL;
        }
        Py_DECREF(v);
    }
    if (PyModule_AddObject(m, "FORMATS", formats) < 0) {
        Py_DECREF(formats);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
