/* controllers._kernels: the optional C fast path of the shipped AirSTAR laws' frame.
 *
 * One call runs the whole `update` of BaselineLaw (controllers/baseline.py), DFMRACLaw or
 * MRACLaw (controllers/adaptive.py) on the law's own state arrays, in place: the Python
 * `python_update` of each class stays the definition and tests/test_law_kernels.py compares the
 * two. A frame of these laws is ~20 numpy calls on vectors of 3 to 45 elements; their dispatch
 * costs ~20x the arithmetic, which here is a few hundred multiply-adds.
 *
 * The state stays where the Python code keeps it (the servo buffer z, the linear terms'
 * values, the basis, the weights and gains with their delay lines, whose ring index `_k` and
 * the servo's `_started` flag are read and written as the Python attributes), so a law may
 * switch between the two paths at any frame and `reset()`, `signals()` are the Python ones.
 * `segments` runs the same frame, then mixes its channels to the surface segments (the
 * design's mixing and trim offset, given once with `mix`): the ground's whole step in one call.
 *
 * Arithmetic: the operations of the Python code, element by element, with two differences of
 * rounding only: a matrix product sums its terms in index order (numpy's BLAS kernels sum
 * them in blocks, with FMA, in an order that depends on the CPU), and tanh is libm's (numpy's
 * own SIMD tanh may differ from it in the last bit). Non-finite values propagate as IEEE
 * arithmetic makes them (a NaN stays a NaN, not necessarily with the same payload).
 * Build: -O2 -ffp-contract=off -fno-fast-math, so that the order written here is the one run
 * and it is the same on every machine.
 *
 * Each equation is the one cited at the corresponding line of the Python definition.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>

#define MAX_VIEWS 48
#define MAX_GAIN_LAWS 2

enum { BASELINE = 0, DFMRAC = 1, MRAC = 2 };

/* K(t) = Xi K(t - tau_e) + kappa z e^T P B G on rows [row0, row0 + rows) of the regressor
 * (DerivativeFreeGain.update, eqs 154-155) */
typedef struct {
    int row0, rows, frames, per_row_kappa;
    const double *kappa;    /* (rows,) or (1,) */
    double xi;              /* the delay line's scalar scale */
    double *kz, *gains, *hist;   /* (rows,), (rows, 3), (frames, rows, 3) */
    PyObject *line;         /* its DelayLine (for `_k`) */
} GainLaw;

typedef struct {
    PyObject_HEAD
    int kind;
    Py_buffer views[MAX_VIEWS];
    int nviews;
    PyObject *refs[MAX_GAIN_LAWS + 3];
    int nrefs;
    /* RateServo and LinearTerms */
    PyObject *servo;
    const int64_t *y_idx;
    const double *trim_plant;
    double *z;
    int r, n, nz, n_idx;
    const double *maps;
    double *values;
    int nv, next_off, nominal_off;
    double *out;
    const double *trim;
    int m;
    /* SeparableBasis (sigmoid, contiguous or not) */
    double *beta, *deriv;
    int s, boff, xbar_off;
    const int64_t *bidx;
    /* DF-MRAC (DerivativeFreeWeights, DerivativeFreeGain, DFMRACLaw) */
    int e_pb_off, e_pbg_off, u_n_off, reg_off, n_reg, n_gain_laws, alr;
    GainLaw gl[MAX_GAIN_LAWS];
    const double *gains, *gt_kg, *gain, *km_gain, *output;
    double *bx_k1e, *coupling, *rhs, *denom, *e_pb_gain, *w, *whist, *k_terms, *out_terms;
    double kappa_m, omega1;
    int w_frames, n_out_terms;
    PyObject *wline;
    /* MRAC (GradientWeights, MRACLaw) */
    int e_bar_off;
    const double *dt_gamma;
    double *step, *u_ad, *e_dtg;
    double sigma, e_sigma, k_grad, to_rad;
    /* the channels mixed to segments (`mix`, then `segments`): seg = mixing out + offset */
    const double *mixing, *seg_offset;
    double *seg;
    int n_seg;
} LawFrame;

static PyObject *str_k, *str_started;

/* ---- construction: the spec is a dict built by the law (`_kernel_spec`) ---- */

static PyObject *
item(PyObject *spec, const char *key)
{
    PyObject *v = PyDict_GetItemString(spec, key);  /* borrowed */
    if (v == NULL)
        PyErr_Format(PyExc_KeyError, "kernel spec lacks %s", key);
    return v;
}

/* a C-contiguous float64 ('d') or int64 ('q'/'l') buffer of `count` items (-1: any) */
static void *
buf(LawFrame *self, PyObject *spec, const char *key, char fmt, Py_ssize_t count)
{
    PyObject *obj = item(spec, key);
    if (obj == NULL)
        return NULL;
    if (self->nviews >= MAX_VIEWS) {
        PyErr_SetString(PyExc_ValueError, "kernel spec: too many arrays");
        return NULL;
    }
    Py_buffer *v = &self->views[self->nviews];
    if (PyObject_GetBuffer(obj, v, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) < 0)
        return NULL;
    self->nviews++;
    const char *f = v->format ? v->format : "B";
    if (*f == '<' || *f == '=' || *f == '@')
        f++;
    int ok = v->itemsize == 8 && f[1] == '\0' &&
             (f[0] == fmt || (fmt == 'q' && f[0] == 'l' && sizeof(long) == 8));
    if (!ok || (count >= 0 && v->len / 8 != count)) {
        PyErr_Format(PyExc_ValueError, "kernel spec: %s is not a C-contiguous %s array of %zd",
                     key, fmt == 'd' ? "float64" : "int64", count);
        return NULL;
    }
    return v->buf;
}

static int
num(PyObject *spec, const char *key, double *out)
{
    PyObject *o = item(spec, key);
    if (o == NULL)
        return -1;
    *out = PyFloat_AsDouble(o);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int
whole(PyObject *spec, const char *key, int *out)
{
    PyObject *o = item(spec, key);
    if (o == NULL)
        return -1;
    long v = PyLong_AsLong(o);
    if (v == -1 && PyErr_Occurred())
        return -1;
    if (v < 0 || v > 1 << 20) {
        PyErr_Format(PyExc_ValueError, "kernel spec: %s = %ld out of range", key, v);
        return -1;
    }
    *out = (int)v;
    return 0;
}

static PyObject *
keep(LawFrame *self, PyObject *spec, const char *key)
{
    PyObject *o = item(spec, key);
    if (o == NULL)
        return NULL;
    if (self->nrefs >= (int)(sizeof self->refs / sizeof self->refs[0])) {
        PyErr_SetString(PyExc_ValueError, "kernel spec: too many objects");
        return NULL;
    }
    Py_INCREF(o);
    self->refs[self->nrefs++] = o;
    return o;
}

static int
init_servo(LawFrame *self, PyObject *spec)
{
    if (whole(spec, "r", &self->r) || whole(spec, "n", &self->n) ||
        whole(spec, "n_idx", &self->n_idx) || whole(spec, "n_values", &self->nv) ||
        whole(spec, "next_off", &self->next_off) || whole(spec, "m", &self->m))
        return -1;
    self->nz = self->r + 2 * self->n;
    if (self->n_idx > self->n || self->next_off + self->nz - self->r - self->n_idx > self->nv) {
        PyErr_SetString(PyExc_ValueError, "kernel spec: inconsistent servo sizes");
        return -1;
    }
    if ((self->servo = keep(self, spec, "servo")) == NULL ||
        !(self->y_idx = buf(self, spec, "y_idx", 'q', self->n_idx)) ||
        !(self->trim_plant = buf(self, spec, "trim_plant", 'd', self->n_idx)) ||
        !(self->z = buf(self, spec, "z", 'd', self->nz)) ||
        !(self->maps = buf(self, spec, "maps", 'd', (Py_ssize_t)self->nz * self->nv)) ||
        !(self->values = buf(self, spec, "values", 'd', self->nv)) ||
        !(self->out = buf(self, spec, "out", 'd', self->m)) ||
        !(self->trim = buf(self, spec, "trim", 'd', self->m)))
        return -1;
    for (int i = 0; i < self->n_idx; i++)
        if (self->y_idx[i] < 0 || self->y_idx[i] > 4096) {
            PyErr_SetString(PyExc_ValueError, "kernel spec: sensor index out of range");
            return -1;
        }
    return 0;
}

static int
init_basis(LawFrame *self, PyObject *spec)
{
    if (whole(spec, "s", &self->s) || whole(spec, "basis_offset", &self->boff) ||
        whole(spec, "xbar_off", &self->xbar_off))
        return -1;
    if (self->boff > 1 || self->boff > self->s || self->xbar_off + self->n > self->nv) {
        PyErr_SetString(PyExc_ValueError, "kernel spec: inconsistent basis sizes");
        return -1;
    }
    if (!(self->beta = buf(self, spec, "beta", 'd', self->s)) ||
        !(self->deriv = buf(self, spec, "deriv", 'd', self->s)) ||
        !(self->bidx = buf(self, spec, "basis_idx", 'q', self->s - self->boff)))
        return -1;
    for (int i = 0; i < self->s - self->boff; i++)
        if (self->bidx[i] < 0 || self->bidx[i] >= self->n) {
            PyErr_SetString(PyExc_ValueError, "kernel spec: basis index out of range");
            return -1;
        }
    return 0;
}

static int
init_gain_law(LawFrame *self, PyObject *spec, GainLaw *g)
{
    if (whole(spec, "row0", &g->row0) || whole(spec, "rows", &g->rows) ||
        whole(spec, "frames", &g->frames) || whole(spec, "per_row_kappa", &g->per_row_kappa) ||
        num(spec, "xi", &g->xi))
        return -1;
    if (g->row0 + g->rows > self->nv || g->frames < 1) {
        PyErr_SetString(PyExc_ValueError, "kernel spec: gain law rows out of range");
        return -1;
    }
    if (!(g->kappa = buf(self, spec, "kappa", 'd', g->per_row_kappa ? g->rows : 1)) ||
        !(g->kz = buf(self, spec, "kz", 'd', g->rows)) ||
        !(g->gains = buf(self, spec, "gains", 'd', 3 * g->rows)) ||
        !(g->hist = buf(self, spec, "history", 'd', (Py_ssize_t)g->frames * g->rows * 3)) ||
        !(g->line = keep(self, spec, "line")))
        return -1;
    return 0;
}

static int
init_dfmrac(LawFrame *self, PyObject *spec)
{
    int s = self->s, m = self->m;
    if (whole(spec, "e_pb_off", &self->e_pb_off) || whole(spec, "e_pbg_off", &self->e_pbg_off) ||
        whole(spec, "u_n_off", &self->u_n_off) || whole(spec, "n_reg", &self->n_reg) ||
        whole(spec, "reg_off", &self->reg_off) ||
        whole(spec, "alr", &self->alr) || whole(spec, "w_frames", &self->w_frames) ||
        num(spec, "kappa_m", &self->kappa_m) || num(spec, "omega1", &self->omega1))
        return -1;
    self->n_out_terms = 3 + m + 1;
    if (self->e_pb_off + m > self->nv || self->e_pbg_off + 3 > self->nv ||
        self->u_n_off + 3 > self->nv || self->reg_off + self->n_reg > self->nv ||
        self->w_frames < 1 ||
        self->n_reg != self->r + self->n) {
        PyErr_SetString(PyExc_ValueError, "kernel spec: inconsistent DF-MRAC sizes");
        return -1;
    }
    PyObject *laws = item(spec, "gain_laws");
    if (laws == NULL)
        return -1;
    if (!PyList_Check(laws) || PyList_GET_SIZE(laws) < 1 ||
        PyList_GET_SIZE(laws) > MAX_GAIN_LAWS) {
        PyErr_SetString(PyExc_ValueError, "kernel spec: gain_laws must be a list of 1 or 2");
        return -1;
    }
    self->n_gain_laws = (int)PyList_GET_SIZE(laws);
    for (int i = 0; i < self->n_gain_laws; i++) {
        PyObject *g = PyList_GET_ITEM(laws, i);
        if (!PyDict_Check(g)) {
            PyErr_SetString(PyExc_ValueError, "kernel spec: a gain law is not a dict");
            return -1;
        }
        if (init_gain_law(self, g, &self->gl[i]))
            return -1;
    }
    if (!(self->gains = buf(self, spec, "gains", 'd', 3 * self->n_reg)) ||
        !(self->gt_kg = buf(self, spec, "gt_kg", 'd', 3 * m)) ||
        !(self->gain = buf(self, spec, "gain", 'd', m)) ||
        !(self->km_gain = buf(self, spec, "km_gain", 'd', m)) ||
        !(self->output = buf(self, spec, "output", 'd', (Py_ssize_t)m * self->n_out_terms)) ||
        !(self->bx_k1e = buf(self, spec, "bx_k1e", 'd', 3 * s)) ||
        !(self->coupling = buf(self, spec, "coupling", 'd', s * m)) ||
        !(self->rhs = buf(self, spec, "rhs", 'd', s * m)) ||
        !(self->denom = buf(self, spec, "denom", 'd', s * m)) ||
        !(self->e_pb_gain = buf(self, spec, "e_pb_gain", 'd', m)) ||
        !(self->w = buf(self, spec, "weights", 'd', s * m)) ||
        !(self->whist = buf(self, spec, "w_history", 'd', (Py_ssize_t)self->w_frames * s * m)) ||
        !(self->k_terms = buf(self, spec, "k_terms", 'd', 3)) ||
        !(self->out_terms = buf(self, spec, "out_terms", 'd', self->n_out_terms)) ||
        !(self->wline = keep(self, spec, "w_line")))
        return -1;
    return 0;
}

static int
init_mrac(LawFrame *self, PyObject *spec)
{
    int s = self->s, m = self->m;
    if (whole(spec, "e_pb_off", &self->e_pb_off) || whole(spec, "e_bar_off", &self->e_bar_off) ||
        whole(spec, "nominal_off", &self->nominal_off) || num(spec, "sigma", &self->sigma) ||
        num(spec, "e_sigma", &self->e_sigma) || num(spec, "k_grad", &self->k_grad) ||
        num(spec, "to_rad", &self->to_rad))
        return -1;
    if (self->e_pb_off + m > self->nv || self->e_bar_off + self->n > self->nv ||
        self->nominal_off + m > self->nv) {
        PyErr_SetString(PyExc_ValueError, "kernel spec: inconsistent MRAC sizes");
        return -1;
    }
    if (!(self->dt_gamma = buf(self, spec, "dt_gamma", 'd', m)) ||
        !(self->w = buf(self, spec, "weights", 'd', s * m)) ||
        !(self->step = buf(self, spec, "step", 'd', s * m)) ||
        !(self->u_ad = buf(self, spec, "u_ad", 'd', m)) ||
        !(self->e_dtg = buf(self, spec, "e_dtg", 'd', m)))
        return -1;
    return 0;
}

static void
frame_dealloc(LawFrame *self)
{
    for (int i = 0; i < self->nviews; i++)
        PyBuffer_Release(&self->views[i]);
    for (int i = 0; i < self->nrefs; i++)
        Py_DECREF(self->refs[i]);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *
frame_new(PyTypeObject *type, PyObject *args, PyObject *kwds)
{
    PyObject *spec;
    if (!PyArg_ParseTuple(args, "O!:LawFrame", &PyDict_Type, &spec))
        return NULL;
    LawFrame *self = (LawFrame *)type->tp_alloc(type, 0);
    if (self == NULL)
        return NULL;
    int err = whole(spec, "kind", &self->kind) || init_servo(self, spec);
    if (!err && self->kind == BASELINE) {
        err = whole(spec, "nominal_off", &self->nominal_off);
        if (!err && self->nominal_off + self->m > self->nv) {
            PyErr_SetString(PyExc_ValueError, "kernel spec: nominal out of range");
            err = 1;
        }
    }
    else if (!err && (self->kind == DFMRAC || self->kind == MRAC))
        err = init_basis(self, spec) ||
              (self->kind == DFMRAC ? init_dfmrac(self, spec) : init_mrac(self, spec));
    else if (!err) {
        PyErr_Format(PyExc_ValueError, "kernel spec: unknown kind %d", self->kind);
        err = 1;
    }
    if (err) {
        Py_DECREF(self);
        return NULL;
    }
    return (PyObject *)self;
}

/* ---- the frame ---- */

/* a DelayLine's ring index `_k` (-1 and an exception if it is not an int in [0, frames)) */
static long
ring_index(PyObject *line, int frames)
{
    PyObject *k = PyObject_GetAttr(line, str_k);
    if (k == NULL)
        return -1;
    long v = PyLong_AsLong(k);
    Py_DECREF(k);
    if (v == -1 && PyErr_Occurred())
        return -1;
    if (v < 0 || v >= frames) {
        PyErr_SetString(PyExc_ValueError, "delay line index out of range");
        return -1;
    }
    return v;
}

/* DelayLine.push's advance: _k = k + 1 (mod frames) */
static int
ring_advance(PyObject *line, long k, int frames)
{
    PyObject *next = PyLong_FromLong(k + 1 < frames ? k + 1 : 0);
    if (next == NULL)
        return -1;
    int rc = PyObject_SetAttr(line, str_k, next);
    Py_DECREF(next);
    return rc;
}

/* a read-only float64 or float32 vector of `count` items (at least, unless `exact`), of
 * any stride (a row of a column selection, a column of a frame table); 0 = declined */
static int
input(PyObject *obj, Py_buffer *v, Py_ssize_t count, int exact, int *is_f32)
{
    if (PyObject_GetBuffer(obj, v, PyBUF_STRIDES | PyBUF_FORMAT) < 0) {
        PyErr_Clear();
        return 0;
    }
    const char *f = v->format ? v->format : "B";
    if (*f == '<' || *f == '=' || *f == '@')
        f++;
    *is_f32 = f[0] == 'f' && v->itemsize == 4;
    Py_ssize_t len = v->ndim == 1 ? v->shape[0] : -1;
    if (!((f[0] == 'd' && v->itemsize == 8) || *is_f32) || f[1] != '\0' || v->ndim != 1 ||
        (exact ? len != count : len < count)) {
        PyBuffer_Release(v);
        return 0;
    }
    return 1;
}

static inline double
elem(const Py_buffer *v, int f32, Py_ssize_t i)
{
    const char *p = (const char *)v->buf + i * v->strides[0];
    return f32 ? (double)*(const float *)p : *(const double *)p;
}

/* RateServo.measure, then LinearTerms.evaluate (values = z @ maps); -1 on error */
static int
measure_and_evaluate(LawFrame *self, const Py_buffer *y, int yf, const Py_buffer *c, int cf)
{
    double *z = self->z, *plant = z + self->r, *x = z + self->r, *x_m = z + self->r + self->n;
    for (int i = 0; i < self->n_idx; i++)
        plant[i] = elem(y, yf, self->y_idx[i]) - self->trim_plant[i];
    for (int i = 0; i < self->r; i++)
        z[i] = elem(c, cf, i);
    PyObject *flag = PyObject_GetAttr(self->servo, str_started);
    if (flag == NULL)
        return -1;
    int started = PyObject_IsTrue(flag);
    Py_DECREF(flag);
    if (started < 0)
        return -1;
    if (!started) {                                  /* x_m starts at x (e = 0 at engagement) */
        for (int i = 0; i < self->n; i++)
            x_m[i] = x[i];
        if (PyObject_SetAttr(self->servo, str_started, Py_True) < 0)
            return -1;
    }
    const int nv = self->nv;
    for (int j = 0; j < nv; j++)
        self->values[j] = 0.0;
    for (int i = 0; i < self->nz; i++) {             /* z @ maps, summed over z in order */
        const double zi = z[i], *row = self->maps + (Py_ssize_t)i * nv;
        for (int j = 0; j < nv; j++)
            self->values[j] += zi * row[j];
    }
    return 0;
}

/* RateServo.advance: [x_I, x_m] = next_state */
static void
advance(LawFrame *self)
{
    double *next = self->z + self->r + self->n_idx;
    const double *v = self->values + self->next_off;
    for (int i = 0; i < self->nz - self->r - self->n_idx; i++)
        next[i] = v[i];
}

/* SeparableBasis.evaluate (sigmoid): beta = [1, tanh(x_i / 2)] */
static void
basis_evaluate(LawFrame *self)
{
    const double *x = self->values + self->xbar_off;
    for (int i = 0; i < self->s - self->boff; i++)
        self->beta[self->boff + i] = tanh(x[self->bidx[i]] * 0.5);
}

/* SeparableBasis.derivative (sigmoid): (1 - f^2) / 2 as f f (-1/2) + 1/2 */
static void
basis_derivative(LawFrame *self)
{
    for (int i = self->boff; i < self->s; i++) {
        const double f = self->beta[i];
        self->deriv[i] = f * f * -0.5 + 0.5;
    }
}

static int
gain_law_update(LawFrame *self, GainLaw *g, const double *e_pbg)
{
    long k = ring_index(g->line, g->frames);
    if (k < 0)
        return -1;
    const double *z = self->values + g->row0;        /* its rows of the regressor [r, x_bar] */
    double *slot = g->hist + (Py_ssize_t)k * g->rows * 3;
    for (int i = 0; i < g->rows; i++) {
        g->kz[i] = z[i] * g->kappa[g->per_row_kappa ? i : 0];
        for (int c = 0; c < 3; c++) {
            double v = g->kz[i] * e_pbg[c];           /* kappa z e^T P B G (eqs 154-155) */
            v += slot[3 * i + c];                    /* + Xi K(t - tau_e), stored scaled */
            g->gains[3 * i + c] = v;
            slot[3 * i + c] = v * g->xi;             /* push: Xi K(t) */
        }
    }
    return ring_advance(g->line, k, g->frames);
}

static int
dfmrac_update(LawFrame *self)
{
    const int s = self->s, m = self->m;
    const double *vals = self->values, *e_pb = vals + self->e_pb_off;
    const double *e_pbg = vals + self->e_pbg_off, *u_n = vals + self->u_n_off;
    basis_evaluate(self);
    for (int i = 0; i < self->n_gain_laws; i++)      /* eqs 155 (K_2e), 154 (K_1e) */
        if (gain_law_update(self, &self->gl[i], e_pbg))
            return -1;
    const double *k1e = self->gains + 3 * self->r;   /* K_1e rows of [K_2e; K_1e] */
    if (self->alr) {                                 /* beta_x K_1e G^T kappa_m Gamma */
        basis_derivative(self);
        for (int i = 0; i < self->boff * 3; i++)
            self->bx_k1e[i] = 0.0;
        for (int i = self->boff; i < s; i++)
            for (int c = 0; c < 3; c++)
                self->bx_k1e[3 * i + c] = self->deriv[i] * k1e[3 * self->bidx[i - self->boff] + c];
        for (int i = 0; i < s; i++)
            for (int j = 0; j < m; j++) {
                double acc = 0.0;
                for (int c = 0; c < 3; c++)
                    acc += self->bx_k1e[3 * i + c] * self->gt_kg[m * c + j];
                self->coupling[m * i + j] = acc;
            }
    }
    long k = ring_index(self->wline, self->w_frames);   /* eq 153 solved exactly (diagonal S) */
    if (k < 0)
        return -1;
    double *slot = self->whist + (Py_ssize_t)k * s * m;
    for (int j = 0; j < m; j++)
        self->e_pb_gain[j] = e_pb[j] * self->gain[j];
    const int damped = self->alr && self->kappa_m != 0.0;
    for (int i = 0; i < s; i++) {
        const double dd = self->deriv[i] * self->deriv[i];
        for (int j = 0; j < m; j++) {
            const int ij = m * i + j;
            double rhs = self->beta[i] * self->e_pb_gain[j];   /* beta e^T P B Gamma */
            if (self->alr)
                rhs -= self->coupling[ij];                       /* - kappa_m C Gamma */
            rhs += slot[ij];                                     /* + Omega_1 W(t - tau) */
            self->rhs[ij] = rhs;
            double w = rhs;
            if (damped) {                       /* / (1 + kappa_m S_ii Gamma_j) */
                double den = dd * self->km_gain[j];
                den += 1.0;
                self->denom[ij] = den;
                w = rhs / den;
            }
            self->w[ij] = w;
            slot[ij] = w * self->omega1;                         /* push: Omega_1 W(t) */
        }
    }
    if (ring_advance(self->wline, k, self->w_frames))
        return -1;
    /* channels = trim + G_bar [u_n - K_1e^T x - K_2e^T r] - W^T beta  (eqs 151, 152) */
    for (int c = 0; c < 3; c++) {
        double acc = 0.0;
        for (int i = 0; i < self->n_reg; i++)
            acc += vals[self->reg_off + i] * self->gains[3 * i + c];
        self->k_terms[c] = acc;
        self->out_terms[c] = u_n[c] - acc;
    }
    for (int j = 0; j < m; j++) {
        double acc = 0.0;
        for (int i = 0; i < s; i++)
            acc += self->beta[i] * self->w[m * i + j];
        self->out_terms[3 + j] = acc;                /* u_ad = W^T beta (deg) */
    }
    for (int j = 0; j < m; j++) {
        double acc = 0.0;
        const double *row = self->output + (Py_ssize_t)j * self->n_out_terms;
        for (int i = 0; i < self->n_out_terms; i++)
            acc += row[i] * self->out_terms[i];
        self->out[j] = acc;
    }
    return 0;
}

static void
mrac_update(LawFrame *self)
{
    const int s = self->s, m = self->m;
    const double *vals = self->values, *eb = vals + self->e_bar_off, *e_pb = vals + self->e_pb_off;
    basis_evaluate(self);
    basis_derivative(self);
    double ee = 0.0;
    for (int i = 0; i < self->n; i++)
        ee += eb[i] * eb[i];
    const double e_norm = sqrt(ee);
    for (int j = 0; j < m; j++)
        self->e_dtg[j] = e_pb[j] * self->dt_gamma[j];
    for (int i = 0; i < s * m; i++) {                /* eq 7 data term (Euler) */
        self->step[i] = self->beta[i / m] * self->e_dtg[i % m];
        self->w[i] += self->step[i];
    }
    const double damp = self->sigma + self->e_sigma * e_norm;   /* eq 36 / eq 10 */
    int any_gram = 0;
    for (int i = 0; i < s; i++)
        any_gram |= self->deriv[i] * self->deriv[i] != 0.0;
    if (damp != 0.0 || (self->k_grad != 0.0 && any_gram)) {     /* eq 33, diagonal: exact */
        for (int i = 0; i < s; i++) {
            const double d = damp + self->k_grad * (self->deriv[i] * self->deriv[i]);
            for (int j = 0; j < m; j++) {
                double den = d * self->dt_gamma[j];
                den += 1.0;
                self->w[m * i + j] /= den;
            }
        }
    }
    const double *nominal = vals + self->nominal_off;
    for (int j = 0; j < m; j++) {
        double acc = 0.0;
        for (int i = 0; i < s; i++)
            acc += self->beta[i] * self->w[m * i + j];
        self->u_ad[j] = acc * self->to_rad;
        self->out[j] = nominal[j] - self->u_ad[j] + self->trim[j];
    }
}

PyDoc_STRVAR(frame_call_doc,
"frame(y, cmd) -> bool\n\n"
"One `update` of the law on its state, its channels written to the spec's `out`; False\n"
"(nothing changed) if y or cmd is not a 1-D float64/float32 buffer long enough.");

static PyObject *
frame_call(LawFrame *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "frame(y, cmd) takes 2 arguments");
        return NULL;
    }
    Py_buffer y, c;
    int yf, cf;
    Py_ssize_t y_need = 0;
    for (int i = 0; i < self->n_idx; i++)
        if (self->y_idx[i] + 1 > y_need)
            y_need = (Py_ssize_t)self->y_idx[i] + 1;
    if (!input(args[0], &y, y_need, 0, &yf))
        Py_RETURN_FALSE;
    if (!input(args[1], &c, self->r, 1, &cf)) {
        PyBuffer_Release(&y);
        Py_RETURN_FALSE;
    }
    int rc = measure_and_evaluate(self, &y, yf, &c, cf);
    PyBuffer_Release(&y);
    PyBuffer_Release(&c);
    if (rc == 0) {
        if (self->kind == DFMRAC)
            rc = dfmrac_update(self);
        else if (self->kind == MRAC)
            mrac_update(self);
        else
            for (int j = 0; j < self->m; j++)
                self->out[j] = self->values[self->nominal_off + j] + self->trim[j];
    }
    if (rc)
        return NULL;
    advance(self);
    Py_RETURN_TRUE;
}

PyDoc_STRVAR(mix_doc,
"mix(spec) -> None\n\n"
"Configure `segments` once: spec {\"mixing\": (S, M) float64, \"offset\": (S,),\n"
"\"segments\": (S,) out}, all C-contiguous, M the law's channels.");

static PyObject *
mix(LawFrame *self, PyObject *spec)
{
    if (!PyDict_Check(spec)) {
        PyErr_SetString(PyExc_TypeError, "mix(spec) takes a dict");
        return NULL;
    }
    if (self->seg != NULL) {
        PyErr_SetString(PyExc_ValueError, "mix: already configured");
        return NULL;
    }
    int n_seg;
    PyObject *seg = item(spec, "segments");
    if (seg == NULL || (n_seg = (int)PyObject_Length(seg)) < 0)
        return NULL;
    const double *mixing = buf(self, spec, "mixing", 'd', (Py_ssize_t)n_seg * self->m);
    const double *offset = mixing ? buf(self, spec, "offset", 'd', n_seg) : NULL;
    double *out = offset ? buf(self, spec, "segments", 'd', n_seg) : NULL;
    if (out == NULL)
        return NULL;
    self->mixing = mixing;
    self->seg_offset = offset;
    self->n_seg = n_seg;
    self->seg = out;
    Py_RETURN_NONE;
}

PyDoc_STRVAR(segments_doc,
"segments(y, cmd) -> True | False | int\n\n"
"`frame(y, cmd)`, then the segments = mixing channels + offset (products summed in index\n"
"order) into the `mix` spec's buffer: True; False if `frame` declined the inputs (nothing\n"
"changed); the index of the first non-finite channel if there is one (the law has run its\n"
"frame; nothing is mixed).");

static PyObject *
segments(LawFrame *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (self->seg == NULL) {
        PyErr_SetString(PyExc_ValueError, "segments: call mix(spec) first");
        return NULL;
    }
    PyObject *ran = frame_call(self, args, nargs);
    if (ran != Py_True)
        return ran;  /* False, or NULL with the exception */
    Py_DECREF(ran);
    const int m = self->m;
    for (int j = 0; j < m; j++)
        if (!isfinite(self->out[j]))
            return PyLong_FromLong(j);
    for (int i = 0; i < self->n_seg; i++) {
        const double *row = self->mixing + (Py_ssize_t)i * m;
        double acc = 0.0;
        for (int j = 0; j < m; j++)
            acc += row[j] * self->out[j];
        self->seg[i] = acc + self->seg_offset[i];
    }
    Py_RETURN_TRUE;
}

static PyMethodDef frame_methods[] = {
    {"frame", (PyCFunction)(void (*)(void))frame_call, METH_FASTCALL, frame_call_doc},
    {"mix", (PyCFunction)mix, METH_O, mix_doc},
    {"segments", (PyCFunction)(void (*)(void))segments, METH_FASTCALL, segments_doc},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject LawFrameType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "controllers._kernels.LawFrame",
    .tp_basicsize = sizeof(LawFrame),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = PyDoc_STR("LawFrame(spec: dict): the C frame of one shipped law, on its arrays"),
    .tp_new = frame_new,
    .tp_dealloc = (destructor)frame_dealloc,
    .tp_methods = frame_methods,
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "_kernels",
    "C fast path of the shipped AirSTAR laws' frame (controllers.kernels).", -1, NULL,
};

PyMODINIT_FUNC
PyInit__kernels(void)
{
    if (PyType_Ready(&LawFrameType) < 0)
        return NULL;
    str_k = PyUnicode_InternFromString("_k");
    str_started = PyUnicode_InternFromString("_started");
    if (str_k == NULL || str_started == NULL)
        return NULL;
    PyObject *mod = PyModule_Create(&module_def);
    if (mod == NULL)
        return NULL;
    Py_INCREF(&LawFrameType);
    if (PyModule_AddObject(mod, "LawFrame", (PyObject *)&LawFrameType) < 0) {
        Py_DECREF(&LawFrameType);
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
