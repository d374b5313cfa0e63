"""Load-resistance study of the reference ball-screw transducer: ``python -m studies.load_resistance``.

The study itself is :mod:`regenopt.studies.load_resistance`.
"""
