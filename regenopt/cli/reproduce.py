"""``regenopt reproduce STUDY``: rerun a published analysis, writing its figures and summary.

Studies live in :mod:`regenopt.studies` (installed with the package); each declares its own
options (``add_arguments``) and runs from the parsed arguments (``run_from_args``). No physics
here.
"""

from __future__ import annotations

import argparse
import importlib

from ..studies import STUDIES

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce a published analysis (figures, summary.json, validation tables)",
        description="Reproduce a published analysis: every figure, a summary.json of the "
                    "headline numbers with their provenance, and the validation tables.",
    )
    studies = p.add_subparsers(dest="study", metavar="STUDY", parser_class=type(p))
    studies.required = True
    for name, module_name in STUDIES.items():
        module = importlib.import_module(module_name)
        sp = studies.add_parser(name, help=(module.__doc__ or name).split("\n")[0],
                                description=(module.__doc__ or name).split("\n")[0])
        module.add_arguments(sp)
        sp.set_defaults(run=run, study_module=module, out_kind="folder")


def run(args: argparse.Namespace) -> int:
    # args.out is the result set of --out (renamed to it when the command ends), and
    # args.out_given the folder to name in messages
    return int(args.study_module.run_from_args(args))
