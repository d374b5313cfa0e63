"""CasADi SX functions compiled to C for batches of points, cached by their instruction list.

:class:`regenopt.batch.BatchEvaluator` evaluates one CasADi SX expression graph (parameters
-> covariance -> indices) for thousands of designs. The numpy replay of :mod:`regenopt.batch`
runs one numpy operation per instruction over all designs; this module turns the same
instruction list into C and compiles it once with the system C compiler:

* every work variable of CasADi's virtual machine becomes a vector of :data:`LANES` designs
  (GCC vector extensions), so each instruction is one SIMD operation on 8 designs, and the
  work array (``sz_w`` vectors, 10 kB for the quarter car) stays in the L1 cache;
* inputs and outputs keep the replay's layout, (nnz, N) row-major arrays, read and written
  8 designs at a time, so nothing is transposed or converted;
* the operations are the replay's, in the same order, without contraction into fused
  multiply-adds (``-ffp-contract=off``) or other reassociation; ``fmin``/``fmax`` propagate
  NaN like numpy's ``minimum``/``maximum`` (a compare, a NaN test and a blend). Results agree
  with the replay to the last bit for ``+ - * /`` and ``sqrt`` and to a few ulp for the libm
  functions (``erf``, ``exp``, ``log``);
* an :class:`Iteration` is a kernel with a loop: a graph, then a second graph applied a
  per-point number of times (the squarings of a matrix exponential), then a third; the C
  loop runs per SIMD vector as many steps as its points need, the points ordered by their
  counts in windows of 64, instead of a straight-line graph holding every possible step.

Measured on the half car's graphs (``python -m studies.benchmarks.half_car_evaluate``, 2
cores under load; ratios of the same run): the kernels run about one 512-bit operation per
cycle, so their time follows the instruction count. 4 designs per vector (256 bit) take
1.5x as long as 8, 16 designs per vector (GCC's 1024-bit vectors) 8x; two blocks of 8
interleaved per instruction, C locals instead of the work array, and ``-O3`` gain nothing;
one reciprocal per shared divisor in the C code gained 5-7 % (not done there: it changes
the rounding against the replay; the graphs' eliminations now have one reciprocal per pivot
themselves, :func:`regenopt.lyapunov.reciprocal_casadi`, replay and kernel alike, the half
car's main kernel 6 % faster, the quarter car's 28 %); the loop-free ``fmax`` 7-11 % of the
main graph; the graph's constants as operands of the C code instead of work-array entries
nothing (1.466 against 1.476 us per design of the half car's main kernel).

The shared library is cached in :func:`cache_dir` under the SHA-256 of its C source and the
compiler command, so a structure is compiled once per machine (about 1-4 s) and loaded in
milliseconds afterwards. Where no compiler can be found, or compiling fails,
:func:`compile_functions` returns ``None`` and the reason; callers fall back to the replay and
say so.

Environment
-----------
``REGENOPT_CACHE_DIR``
    Directory of the compiled kernels (default ``$XDG_CACHE_HOME/regenopt``, else
    ``~/.cache/regenopt``). Never the package directory.
``REGENOPT_CC``
    The C compiler to use (default: ``$CC``, else ``cc``, else ``gcc`` on ``PATH``); set to
    ``none`` to disable compilation.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import platform
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["LANES", "CompiledFunction", "Iteration", "cache_dir", "compile_functions",
           "emit_c", "find_compiler"]

#: Designs per SIMD vector of the generated code.
LANES = 8
#: Blocks of :data:`LANES` points an :class:`Iteration` orders by their counts at a time
#: (measured on the half car's squarings, 7-14 per design: 13.3 steps per block unordered,
#: 11.2 in windows of 8 blocks, 10.8 the mean count).
_WINDOW = 8
#: Instructions per C function of the generated code.
PART = 2000
#: Compiler flags: the host's instruction set, no fused multiply-add contraction, no errno
#: (lets sqrt inline); on x86-64 full-width AVX-512 vectors where the CPU has them (measured:
#: 0.25 against 0.50 us per design of the quarter car with GCC's default 256-bit preference).
FLAGS = ("-O2", "-march=native", "-fPIC", "-shared", "-ffp-contract=off", "-fno-math-errno",
         "-std=gnu99", "-Wno-psabi") + (
    ("-mprefer-vector-width=512",) if platform.machine().lower() in ("x86_64", "amd64") else ())


def cache_dir() -> Path:
    """Directory of the compiled kernels: ``$REGENOPT_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/regenopt``, else ``~/.cache/regenopt``."""
    explicit = os.environ.get("REGENOPT_CACHE_DIR")
    if explicit:
        return Path(explicit)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "regenopt"


def find_compiler() -> tuple[str | None, str]:
    """The C compiler to use and how it was found, or ``(None, reason)``."""
    chosen = os.environ.get("REGENOPT_CC")
    if chosen is not None:
        if chosen.strip().lower() in ("", "none", "0", "off"):
            return None, f"compilation disabled (REGENOPT_CC={chosen!r})"
        path = shutil.which(chosen)
        if path is None:
            return None, f"REGENOPT_CC={chosen!r} is not an executable on PATH"
        return path, f"REGENOPT_CC={chosen}"
    cc = os.environ.get("CC")
    for name, how in ((cc, f"CC={cc}"), ("cc", "cc on PATH"), ("gcc", "gcc on PATH")):
        if name:
            path = shutil.which(name)
            if path is not None:
                return path, how
    return None, "no C compiler found (looked for $REGENOPT_CC, $CC, cc and gcc on PATH)"


def _literal(x: float) -> str:
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "(-INFINITY)"
    return float(x).hex()


_PRELUDE = """#include <math.h>
#include <string.h>
#define L {lanes}
typedef double vd __attribute__((vector_size(8 * L)));
#define LANEWISE1(name, expr) static inline vd name(vd x) {{ vd r; \\
  for (int b = 0; b < L; b++) {{ double a = x[b]; r[b] = (expr); }} return r; }}
#define LANEWISE2(name, expr) static inline vd name(vd x, vd y) {{ vd r; \\
  for (int b = 0; b < L; b++) {{ double a = x[b], c = y[b]; r[b] = (expr); }} return r; }}
LANEWISE1(v_sqrt, sqrt(a))
LANEWISE1(v_exp, exp(a))
LANEWISE1(v_log, log(a))
LANEWISE1(v_fabs, fabs(a))
LANEWISE1(v_sign, a > 0 ? 1.0 : (a < 0 ? -1.0 : (a == 0 ? 0.0 : a)))
LANEWISE1(v_erf, erf(a))
LANEWISE1(v_sin, sin(a))
LANEWISE1(v_cos, cos(a))
LANEWISE1(v_tan, tan(a))
LANEWISE1(v_tanh, tanh(a))
LANEWISE1(v_expm1, expm1(a))
LANEWISE1(v_log1p, log1p(a))
LANEWISE2(v_pow, pow(a, c))
typedef long vl __attribute__((vector_size(8 * L)));
/* a != a ? a : (c != c ? c : (a > c ? a : c)) as masks (numpy's NaN-propagating maximum),
   a compare, a NaN test and a blend instead of a loop over the lanes */
static inline vd v_fmax(vd a, vd c) {{ vl m = (a > c) | (a != a);
  return (vd)(((vl)a & m) | ((vl)c & ~m)); }}
static inline vd v_fmin(vd a, vd c) {{ vl m = (a < c) | (a != a);
  return (vd)(((vl)a & m) | ((vl)c & ~m)); }}
LANEWISE2(v_atan2, atan2(a, c))
LANEWISE2(v_hypot, hypot(a, c))
LANEWISE2(v_copysign, copysign(a, c))
LANEWISE2(v_if_else_zero, a != 0 ? c : 0.0)
static inline vd v_load(const double* p) {{ vd v; memcpy(&v, p, sizeof v); return v; }}
static inline void v_store(double* p, vd v) {{ memcpy(p, &v, sizeof v); }}
"""

_DRIVER = """
int {name}_range(long n, long begin, long end, const double* const* in, double* const* out) {{
  long j;
  for (j = begin; j + L <= end; j += L) {name}_block(in, out, n, j);
  if (j < end) {{
    /* a partial block: padded copies (the last design repeated), then the valid part */
    long k = end - j;
    double tin[{nin} * L > 0 ? {nin} * L : 1], tout[{nout} * L > 0 ? {nout} * L : 1];
    const double* pin[{n_in} > 0 ? {n_in} : 1];
    double* pout[{n_out} > 0 ? {n_out} : 1];
    static const long in_nnz[] = {{{in_nnz}}}, out_nnz[] = {{{out_nnz}}};
    long off = 0;
    for (int a = 0; a < {n_in}; a++) {{
      pin[a] = tin + off;
      for (long i = 0; i < in_nnz[a]; i++)
        for (int b = 0; b < L; b++) tin[off + i * L + b] = in[a][i * n + j + (b < k ? b : k - 1)];
      off += in_nnz[a] * L;
    }}
    off = 0;
    for (int a = 0; a < {n_out}; a++) {{ pout[a] = tout + off; off += out_nnz[a] * L; }}
    {name}_block(pin, pout, L, 0);
    for (int a = 0; a < {n_out}; a++)
      for (long i = 0; i < out_nnz[a]; i++)
        for (long b = 0; b < k; b++) out[a][i * n + j + b] = pout[a][i * L + b];
  }}
  return 0;
}}
"""

_UNARY = {"ASSIGN": "{0}", "NEG": "-{0}", "SQRT": "v_sqrt({0})", "SQ": "{0} * {0}",
          "TWICE": "{0} * 2.0", "INV": "1.0 / {0}", "EXP": "v_exp({0})", "LOG": "v_log({0})",
          "FABS": "v_fabs({0})", "SIGN": "v_sign({0})", "ERF": "v_erf({0})",
          "SIN": "v_sin({0})", "COS": "v_cos({0})", "TAN": "v_tan({0})",
          "TANH": "v_tanh({0})", "EXPM1": "v_expm1({0})", "LOG1P": "v_log1p({0})"}
_BINARY = {"ADD": "{0} + {1}", "SUB": "{0} - {1}", "MUL": "{0} * {1}", "DIV": "{0} / {1}",
           "POW": "v_pow({0}, {1})", "CONSTPOW": "v_pow({0}, {1})", "FMIN": "v_fmin({0}, {1})",
           "FMAX": "v_fmax({0}, {1})", "ATAN2": "v_atan2({0}, {1})",
           "HYPOT": "v_hypot({0}, {1})", "COPYSIGN": "v_copysign({0}, {1})",
           "IF_ELSE_ZERO": "v_if_else_zero({0}, {1})"}


_ITERATION_DRIVER = """
int {name}_range(long n, long begin, long end, const double* const* in, double* const* out) {{
  /* windows of W blocks: the window's points are initialised, ordered by their counts and
     regrouped into blocks of similar counts, so that a block runs about as many steps as
     each of its points needs */
  enum {{ W = {window}, M = {m}, C = {c} > 0 ? {c} : 1 }};
  vd tin[{nin} > 0 ? {nin} : 1], count[1], tout[{nout} > 0 ? {nout} : 1], next[M];
  vd state_w[W][M], carry_w[W][C], count_w[W], state[W][M], carry[W][C];
  double key[W * L];
  int order[W * L];
  const double* pin[{n_in} > 0 ? {n_in} : 1];
  double* pout[{n_out} > 0 ? {n_out} : 1];
  static const long in_nnz[] = {{{in_nnz}}}, out_nnz[] = {{{out_nnz}}};
  for (long j0 = begin; j0 < end; j0 += W * L) {{
    long points = end - j0 < W * L ? end - j0 : W * L;
    int blocks = (int)((points + L - 1) / L);
    for (int q = 0; q < blocks; q++) {{
      /* block q's points (beyond the end: the last point repeated) */
      long off = 0;
      for (int a = 0; a < {n_in}; a++) {{
        pin[a] = (const double*)tin + off;
        for (long i = 0; i < in_nnz[a]; i++)
          for (int b = 0; b < L; b++) {{
            long p = q * L + b < points ? q * L + b : points - 1;
            ((double*)tin)[off + i * L + b] = in[a][i * n + j0 + p];
          }}
        off += in_nnz[a] * L;
      }}
      double* pinit[3] = {{(double*)state_w[q], (double*)&count_w[q], (double*)carry_w[q]}};
      {name}_init_block(pin, pinit, L, 0);
    }}
    /* the points by count (insertion sort; a NaN count sorts first, it takes no step) */
    int total = blocks * L;
    for (int t = 0; t < total; t++) {{
      double v = count_w[t / L][t % L];
      int u = t;
      while (u > 0 && !(key[u - 1] <= v)) {{ key[u] = key[u - 1]; order[u] = order[u - 1]; u--; }}
      key[u] = v;
      order[u] = t;
    }}
    for (int t = 0; t < total; t++) {{
      int q = t / L, b = t % L, sq = order[t] / L, sb = order[t] % L;
      for (int i = 0; i < M; i++) state[q][i][b] = state_w[sq][i][sb];
      for (int i = 0; i < C; i++) carry[q][i][b] = carry_w[sq][i][sb];
      count[0][b] = key[t];
      if (b == L - 1 || t == total - 1) {{
        double most = 0.0;
        for (int c = 0; c <= b; c++) if (count[0][c] > most) most = count[0][c];
        if (most > {max_steps}) most = {max_steps};
        const double* pstep[1] = {{(const double*)state[q]}};
        double* pnext[1] = {{(double*)next}};
        for (long s = 0; s < most; s++) {{
          {name}_step_block(pstep, pnext, L, 0);
          vl keep = (count[0] > (double)s);  /* the points that take this step */
          for (int i = 0; i < M; i++)
            state[q][i] = (vd)(((vl)next[i] & keep) | ((vl)state[q][i] & ~keep));
        }}
        long off = 0;
        for (int a = 0; a < {n_out}; a++) {{
          pout[a] = (double*)tout + off;
          off += out_nnz[a] * L;
        }}
        const double* pfinish[2] = {{(const double*)state[q], (const double*)carry[q]}};
        {name}_finish_block(pfinish, pout, L, 0);
        for (int c = 0; c <= b; c++) {{
          int p = order[q * L + c];
          if (p >= points) continue;      /* a repeated point */
          for (int a = 0; a < {n_out}; a++)
            for (long i = 0; i < out_nnz[a]; i++) out[a][i * n + j0 + p] = pout[a][i * L + c];
        }}
      }}
    }}
  }}
  return 0;
}}
"""


@dataclass(frozen=True)
class Iteration:
    """A kernel with a loop: ``step`` applied to a state a per-point number of times.

    For each point, ``init(inputs) -> (state, count, carry)``; then ``state = step(state)``
    ``count`` times (the integer-valued count of that point, at most ``max_steps``; a NaN
    count means none); then ``finish(state, carry) -> outputs``. Compiled, the points of a
    SIMD vector run as many steps as the largest count among them, each point keeping its
    state once its own count is reached (an exact select), so points with similar counts
    should be neighbours. Used for the squarings of a matrix exponential
    (:mod:`regenopt.batch`), where a straight-line graph would hold every possible squaring.

    Attributes
    ----------
    init : casadi.Function
        SX function of the kernel's inputs with three dense column outputs: the state (m), the
        count (1) and what ``finish`` needs besides the state (c entries, may be 0).
    step : casadi.Function
        SX function of the state (m) to the next state (m).
    finish : casadi.Function
        SX function of (state, carry) to the kernel's outputs.
    max_steps : int
        The most steps any point takes.
    """

    init: Any
    step: Any
    finish: Any
    max_steps: int

    def replay(self, make: Any) -> Any:
        """The same computation in numpy: ``make(f)`` turns an SX function into a callable on
        (nnz, N) arrays (:class:`regenopt.batch._Replay`). Returns a callable like a
        :class:`CompiledFunction`'s."""
        init, step, finish = make(self.init), make(self.step), make(self.finish)

        def run(*inputs: np.ndarray) -> list[np.ndarray]:
            state, count, carry = init(*inputs)
            state = np.array(state)
            with np.errstate(invalid="ignore"):
                most = int(min(np.max(np.where(count > 0.0, count, 0.0), initial=0.0),
                               self.max_steps))
                for s in range(most):
                    state = np.where(count > s, step(state)[0], state)
            return finish(state, carry)

        return run

    def n_instructions(self, steps: float | None = None) -> float:
        """Instructions per point with ``steps`` steps (default: ``max_steps``); the compiled
        code holds ``init``, ``step`` and ``finish`` once."""
        steps = self.max_steps if steps is None else steps
        return (self.init.n_instructions() + self.finish.n_instructions()
                + steps * self.step.n_instructions())

    def shapes(self) -> tuple[list[int], list[int]]:
        """Entries of each input and output of the kernel."""
        return ([self.init.nnz_in(i) for i in range(self.init.n_in())],
                [self.finish.nnz_out(i) for i in range(self.finish.n_out())])


class UntranslatableOperation(Exception):
    """A CasADi operation the C generator does not translate (the caller falls back to the
    replay and says why)."""


def emit_c(functions: Mapping[str, Any]) -> str:
    """C source of CasADi SX functions (dense vector inputs and outputs), keyed by the name
    of their kernel, evaluated :data:`LANES` points at a time.

    The generated ``{name}_range(n, begin, end, in, out)`` evaluates points ``begin`` to
    ``end`` of arrays ``in[i]`` of shape (nnz_in(i), n) into ``out[i]`` of shape
    (nnz_out(i), n), row-major.

    Raises
    ------
    UntranslatableOperation
        For an operation the generator does not translate.
    """
    import casadi as ca

    unary = {getattr(ca, "OP_" + k): v for k, v in _UNARY.items()}
    binary = {getattr(ca, "OP_" + k): v for k, v in _BINARY.items()}
    lines = [_PRELUDE.format(lanes=LANES)]
    for name, function in functions.items():
        if isinstance(function, Iteration):
            lines += _emit_iteration(function, name, unary, binary)
        else:
            lines += _emit_one(function, name, unary, binary)
    return "\n".join(lines)


def _emit_iteration(it: Iteration, name: str, unary: Mapping[int, str],
                    binary: Mapping[int, str]) -> list[str]:
    init, step, finish = it.init, it.step, it.finish
    m = init.nnz_out(0)
    if (init.n_out() != 3 or init.nnz_out(1) != 1 or step.n_in() != 1 or step.n_out() != 1
            or step.nnz_in(0) != m or step.nnz_out(0) != m or finish.n_in() != 2
            or finish.nnz_in(0) != m or finish.nnz_in(1) != init.nnz_out(2)):
        raise ValueError(f"iteration {name!r}: init, step and finish do not fit together")
    lines: list[str] = []
    for part, function in (("init", init), ("step", step), ("finish", finish)):
        lines += _emit_one(function, f"{name}_{part}", unary, binary, driver=False)
    in_nnz, out_nnz = it.shapes()
    lines.append(_ITERATION_DRIVER.format(
        name=name, n_in=len(in_nnz), n_out=len(out_nnz), nin=sum(in_nnz), nout=sum(out_nnz),
        m=m, c=init.nnz_out(2), max_steps=int(it.max_steps), window=_WINDOW,
        in_nnz=", ".join(map(str, in_nnz)) or "0", out_nnz=", ".join(map(str, out_nnz)) or "0"))
    return lines


def _emit_one(function: Any, name: str, unary: Mapping[int, str], binary: Mapping[int, str],
              driver: bool = True) -> list[str]:
    import casadi as ca

    size_w = max(function.sz_w(), 1)
    body: list[str] = []
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args = function.instruction_input(k)
        res = function.instruction_output(k)
        if op == ca.OP_INPUT:
            body.append(f"  w[{res[0]}] = v_load(in[{args[0]}] + {args[1]} * n + j);")
        elif op == ca.OP_OUTPUT:
            body.append(f"  v_store(out[{res[0]}] + {res[1]} * n + j, w[{args[0]}]);")
        elif op == ca.OP_CONST:
            c = float(function.instruction_constant(k))
            body.append(f"  w[{res[0]}] = zero + {_literal(c)};")
        elif op in unary:
            body.append(f"  w[{res[0]}] = " + unary[op].format(f"w[{args[0]}]") + ";")
        elif op in binary:
            body.append(f"  w[{res[0]}] = "
                        + binary[op].format(f"w[{args[0]}]", f"w[{args[1]}]") + ";")
        else:
            raise UntranslatableOperation(f"CasADi operation {op} of {function.name()!r}")
    # straight-line code in parts of PART instructions: the compile time of one huge basic
    # block grows faster than its length (the half car's 35 000 instructions: 140 s at -O2
    # in one function)
    lines: list[str] = []
    parts = range(0, max(len(body), 1), PART)
    signature = "(vd* restrict w, const double* const* in, double* const* out, long n, long j)"
    for t, start in enumerate(parts):
        lines += [f"__attribute__((noinline)) static void {name}_part{t}{signature} {{",
                  "  const vd zero = {0};", *body[start:start + PART], "}"]
    lines += [f"static void {name}_block(const double* const* in, double* const* out, "
              "long n, long j) {",
              f"  vd w[{size_w}];",
              *[f"  {name}_part{t}(w, in, out, n, j);" for t in range(len(parts))]]
    lines.append("}")
    if not driver:
        return lines
    n_in, n_out = function.n_in(), function.n_out()
    in_nnz = [function.nnz_in(i) for i in range(n_in)]
    out_nnz = [function.nnz_out(i) for i in range(n_out)]
    lines.append(_DRIVER.format(
        name=name, n_in=n_in, n_out=n_out, nin=sum(in_nnz), nout=sum(out_nnz),
        in_nnz=", ".join(map(str, in_nnz)) or "0", out_nnz=", ".join(map(str, out_nnz)) or "0"))
    return lines


class CompiledFunction:
    """A compiled SX function for N points: the call signature of the numpy replay.

    Parameters
    ----------
    library : pathlib.Path
        The shared library (from :func:`compile_functions`).
    name : str
        The kernel's name in it.
    n_in, n_out : sequence of int
        Number of entries of each input and output.
    threads : int
        Threads the points are split over (``ctypes`` releases the GIL during the call), in
        chunks of whole 64-point windows, :attr:`CHUNKS_PER_THREAD` per thread, that the
        threads take as they get free.
    """

    #: Points per thread below which one thread does all the work.
    MIN_POINTS_PER_THREAD = 4096
    #: Chunks a call's points are split into per thread.
    CHUNKS_PER_THREAD = 4

    def __init__(self, library: Path, name: str, n_in: Sequence[int], n_out: Sequence[int],
                 threads: int = 1) -> None:
        self.library = Path(library)
        self._lib = ctypes.CDLL(str(library))
        self._fn = getattr(self._lib, f"{name}_range")
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_long, ctypes.c_long, ctypes.c_long,
                             ctypes.c_void_p, ctypes.c_void_p]
        self.n_in = list(n_in)
        self.n_out = list(n_out)
        self.threads = max(1, int(threads))

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        """Evaluate for N points: ``inputs[i]`` has shape (nnz_in(i), N)."""
        N = inputs[0].shape[-1]
        ins = [np.ascontiguousarray(x, dtype=float).reshape(n, N)
               for x, n in zip(inputs, self.n_in)]
        outs = [np.empty((n, N)) for n in self.n_out]
        pin = (ctypes.c_void_p * max(len(ins), 1))(*[x.ctypes.data for x in ins])
        pout = (ctypes.c_void_p * max(len(outs), 1))(*[x.ctypes.data for x in outs])
        parts = min(self.threads, max(1, N // self.MIN_POINTS_PER_THREAD))
        if parts == 1:
            self._fn(N, 0, N, pin, pout)
        else:
            # chunks of whole windows (an Iteration's, 64 points), several per thread, taken
            # by the threads as they get free: on a busy machine a thread that gets less
            # of a core does fewer of them instead of holding the others up
            unit = LANES * _WINDOW
            step = max(unit, -(-N // (parts * self.CHUNKS_PER_THREAD) // unit) * unit)
            bounds = [(b, min(b + step, N)) for b in range(0, N, step)]
            with ThreadPoolExecutor(parts) as pool:
                list(pool.map(lambda be: self._fn(N, be[0], be[1], pin, pout), bounds))
        return outs


def _compile(compiler: str, source: str, target: Path,
             flags: Sequence[str] = FLAGS) -> str | None:
    """Compile ``source`` into ``target`` (atomically) with ``flags``; the error text or
    None."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        c_file = Path(tmp) / "kernel.c"
        c_file.write_text(source)
        so_file = Path(tmp) / target.name
        try:
            run = subprocess.run([compiler, *flags, str(c_file), "-o", str(so_file), "-lm"],
                                 capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.TimeoutExpired) as exc:
            return f"{compiler} could not run: {exc}"
        if run.returncode != 0:
            last = (run.stderr.strip().splitlines() or ["(no output)"])[-1]
            return f"{compiler} failed with status {run.returncode}: {last}"
        os.replace(so_file, target)
    return None


def _machine() -> str:
    """What a kernel compiled with ``-march=native`` depends on: the architecture and the
    CPU's instruction-set flags."""
    flags = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                flags = line
                break
    except OSError:
        pass
    return platform.machine() + "\0" + flags


def compile_functions(functions: Mapping[str, Any], *, threads: int = 1,
                      cached_only: bool = False
                      ) -> tuple[dict[str, CompiledFunction] | None, str]:
    """``functions`` compiled into one library (or loaded from the cache), or
    ``(None, reason)``.

    Parameters
    ----------
    functions : mapping of str to casadi.Function or Iteration
        SX functions with dense column-vector inputs and outputs (or iterations of them), by
        kernel name (a C identifier).
    threads : int
        Threads a call splits its points over (see :class:`CompiledFunction`).
    cached_only : bool
        Only load a kernel compiled before (no compilation).

    Returns
    -------
    (dict of str to CompiledFunction, or None; str)
        The compiled functions and where they came from (``"compiled with ..."``,
        ``"cached ..."``), or None and why not (no compiler, a failed compilation, an
        unwritable cache directory).
    """
    try:
        source = emit_c(functions)
    except UntranslatableOperation as exc:
        return None, f"no C translation: {exc}"
    shapes = {name: (f.shapes() if isinstance(f, Iteration) else
                     ([f.nnz_in(i) for i in range(f.n_in())],
                      [f.nnz_out(i) for i in range(f.n_out())]))
              for name, f in functions.items()}

    def load(target: Path) -> dict[str, CompiledFunction]:
        return {name: CompiledFunction(target, name, n_in, n_out, threads)
                for name, (n_in, n_out) in shapes.items()}

    key = hashlib.sha256("\0".join([source, " ".join(FLAGS), _machine()]).encode()
                         ).hexdigest()[:32]
    target = cache_dir() / f"kernel-{key}.so"
    if target.exists():
        try:
            return load(target), f"cached {target}"
        except (OSError, AttributeError):
            pass  # a broken cache entry: compile it again if we can
    if cached_only:
        return None, f"no compiled kernel in {target.parent} yet"
    compiler, how = find_compiler()
    if compiler is None:
        return None, how
    try:
        error = _compile(compiler, source, target)
    except OSError as exc:
        return None, f"cache directory {target.parent} not usable: {exc}"
    if error is not None:
        return None, error
    try:
        return load(target), f"compiled with {compiler} ({how}) into {target}"
    except (OSError, AttributeError) as exc:
        return None, f"compiled kernel {target} does not load: {exc}"
