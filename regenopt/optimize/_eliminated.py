"""Indices of a design from the batch evaluator's eliminated covariance graph (the
``"eliminated"`` NLP).

:class:`regenopt.batch.BatchEvaluator` writes the stationary covariance of a quarter car as
one CasADi SX graph of the varying model parameters: the symbolic block elimination of the
Lyapunov equation built from the one model builder, the indices of
:func:`regenopt.h2.indices_from_covariance` on that X (its ``"fast"`` function; 3 723
instructions for the reference transducer problem). Called on the SX symbols of the design,
the graph is inlined into the NLP, so the NLP has only the design variables (and t and the
epigraph variables) and IPOPT gets CasADi's exact first and second derivatives of it, with
no numeric callback. The graph comes from :func:`regenopt.batch.cached_evaluator` (the one
the front's numeric checks use; its CasADi functions cached on disk), so building the NLP
does not repeat the elimination.

The elimination order of the graph is fixed at the problem's base design (pivots chosen
there); the front's numeric checks (:func:`regenopt.h2.evaluate` values, or the batch with
its residual checks) stay independent of it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping

from ..compiled import FLAGS, PART
from ..errors import ParameterError
from .problem import DesignProblem


def eliminated_graph(problem: DesignProblem, eliminate_filter: bool = False) -> Any:
    """The batch evaluator whose graph gives the indices of ``problem``'s designs.

    Raises
    ------
    ParameterError
        Where the ``"eliminated"`` formulation does not apply: not a quarter car, uncertain
        parameters, ``eliminate_filter``, or a structure the batch evaluator does not take.
    """
    supports = "it supports quarter cars without uncertain parameters; use 'auto'"
    if not problem.is_quarter_car:
        raise ParameterError(f"formulation 'eliminated' does not take a "
                             f"{type(problem.vehicle).__name__} problem; {supports}")
    if problem.uncertain:
        raise ParameterError(f"formulation 'eliminated' does not take uncertain parameters; "
                             f"{supports}")
    if eliminate_filter:
        raise ParameterError("formulation 'eliminated' does not take eliminate_filter (its "
                             "covariance has no variables); use 'lyapunov'")
    batch = problem.batch_evaluator()
    fast = None if batch is None else batch._functions["fast"]
    if fast is None or fast.n_in() != 1 or len(batch._kernel_rows) != len(batch.varying):
        raise ParameterError("formulation 'eliminated': the batch evaluator does not take "
                             f"this model structure; {supports} and the batch evaluator's "
                             "single-input model")
    return batch


def eliminated_indices(batch: Any, values: Mapping[str, Any]) -> dict[str, Any]:
    """Every index {name: SX} of the model parameter ``values`` (SX symbols of the design
    for the varying parameters), through ``batch``'s eliminated covariance graph."""
    import casadi as ca

    p = ca.vertcat(*[values[name] for name in batch.varying])
    out = batch._functions["fast"](p)[1]
    return {name: out[k] for k, name in enumerate(batch.index_names)}


#: The NLP functions IPOPT calls most, which :func:`compiled_derivatives` compiles.
COMPILED_FUNCTIONS = ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


def derivative_functions(x: Any, p: Any, f: Any, g: Any) -> dict[str, Any]:
    """The ``nlpsol`` options ``grad_f``, ``jac_g`` and ``hess_lag`` of the SX NLP
    (``x``, ``p``, ``f``, ``g``) as SX functions, under their ``nlpsol`` names (the upper
    triangle of the Hessian of the Lagrangian, as IPOPT takes it)."""
    import casadi as ca

    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", g.shape[0])
    hessian = ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0]
    return {
        "nlp_grad_f": ca.Function("nlp_grad_f", [x, p], [f, ca.gradient(f, x)], ["x", "p"],
                                  ["f", "grad_f_x"]),
        "nlp_jac_g": ca.Function("nlp_jac_g", [x, p], [g, ca.jacobian(g, x)], ["x", "p"],
                                 ["g", "jac_g_x"]),
        "nlp_hess_l": ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [ca.triu(hessian)],
                                  ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }


#: Compiler flags of the NLP functions: :data:`regenopt.compiled.FLAGS` at ``-O1`` without
#: the passes that walk the work array's aliases (measured on the reference problem's
#: functions, 47 000 instructions, under load: CasADi's code as generated, 17-33 s with
#: ``-O1`` and 22 s with ``-O2``; its work array in memory and cut into parts of
#: :data:`regenopt.compiled.PART` statements (:func:`split_functions`), 6 s with these
#: flags, and the Hessian as fast as before; 1.3 s with ``-O0``, but then only 1.7x
#: faster than CasADi's virtual machine).
NLP_FLAGS = ("-O1", "-fno-tree-dse", "-fno-tree-fre", "-fno-tree-dominator-opts",
             "-fno-ipa-pure-const", "-fno-ipa-reference") + tuple(
    f for f in FLAGS if not f.startswith("-O"))

_BODY = re.compile(r"^static int (casadi_f\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, "
                   r"casadi_int\* iw, casadi_real\* w, int mem\) \{\n", re.M)
_END = "\n  return 0;\n}\n"


def split_functions(source: str, part: int = PART) -> str:
    """CasADi's generated C (``avoid_stack``: the work variables in ``w``) with the body of
    every straight-line function cut into parts of ``part`` statements, each its own C
    function called in order (the same statements in the same order: the same results).
    A body that is not a sequence of simple statements is left as it is."""
    out, pos = [], 0
    for m in _BODY.finditer(source):
        end = source.find(_END, m.end())
        if end < 0:
            continue
        body = source[m.end():end].split("\n")
        if len(body) <= part or not all(
                line.startswith("  ") and line.endswith(";")
                and not line.lstrip().startswith(("for", "while", "casadi_", "{", "}"))
                for line in body):
            continue
        name = m.group(1)
        out.append(source[pos:m.start()])
        calls = []
        for k in range(0, len(body), part):
            piece = f"{name}_part{k // part}"
            out.append(f"static __attribute__((noinline)) void {piece}(const casadi_real** arg, "
                       f"casadi_real** res, casadi_real* w) {{\n"
                       + "\n".join(body[k:k + part]) + "\n}\n\n")
            calls.append(f"  {piece}(arg, res, w);")
        out.append(m.group(0) + "\n".join(calls) + _END)
        pos = end + len(_END)
    out.append(source[pos:])
    return "".join(out)


def compiled_derivatives(x: Any, p: Any, f: Any, g: Any) -> tuple[dict[str, Any] | None, str]:
    """:func:`derivative_functions` as C compiled with the system C compiler, cached on
    disk by the NLP's graph.

    The shared library is stored in :func:`regenopt.compiled.cache_dir` under the SHA-256
    of the serialised function (x, p) -> (f, g), the CasADi version, the compiler, its
    flags, the machine and the source of this module; found there, it is loaded without
    forming the derivatives.

    Returns
    -------
    (dict or None, str)
        ``{name: casadi.external}`` for the ``nlpsol`` options ``grad_f``, ``jac_g`` and
        ``hess_lag`` (keys :data:`COMPILED_FUNCTIONS`), with where they came from; or None
        and the reason (no compiler, ``$REGENOPT_CC=none``, or the compilation failed).
    """
    import hashlib

    import casadi as ca

    from ..compiled import _compile, _machine, cache_dir, find_compiler

    compiler, how = find_compiler()
    if compiler is None:
        return None, how
    oracle = ca.Function("regenopt_nlp", [x, p], [f, g])
    key = hashlib.sha256(Path(__file__).read_bytes())   # how the C is made
    key.update("\0".join([oracle.serialize(), ca.__version__, compiler, *NLP_FLAGS,
                          _machine()]).encode())
    target = cache_dir() / f"nlp-{key.hexdigest()[:32]}.so"
    detail = f"compiled, cached {target}"
    if not target.exists():
        gen = ca.CodeGenerator("regenopt_nlp.c", {"with_header": False, "avoid_stack": True})
        for function in derivative_functions(x, p, f, g).values():
            gen.add(function)
        error = _compile(compiler, split_functions(gen.dump()), target, NLP_FLAGS)
        if error is not None:
            return None, f"compilation failed: {error}"
        detail = f"compiled with {how} into {target}"
    return {name: ca.external(name, str(target)) for name in COMPILED_FUNCTIONS}, detail
