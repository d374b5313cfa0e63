"""Design studies shipped with the library; each module has ``main(argv=None)``.

Thin entry points under ``studies/<name>/`` run them as ``python -m studies.<name>``.
"""
