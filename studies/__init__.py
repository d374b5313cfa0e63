"""Studies: scripts that reproduce published results and run design studies.

Each study has ``main(argv=None)``; run it with ``python -m studies.<name>``.
"""
