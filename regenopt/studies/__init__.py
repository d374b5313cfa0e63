"""Studies shipped with the library (so ``regenopt reproduce`` works on any install).

Each study module has ``add_arguments(parser)``, ``run_study(...)`` and ``main(argv=None)``;
:data:`STUDIES` maps the names ``regenopt reproduce`` accepts to their modules.
"""

from __future__ import annotations

__all__ = ["STUDIES"]

#: Study name -> module (imported lazily by the CLI).
STUDIES: dict[str, str] = {"zuo2013": "regenopt.studies.zuo2013"}
