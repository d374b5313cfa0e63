"""Design studies and reproductions; each module has ``main(argv=None)``."""
