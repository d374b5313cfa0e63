"""Run the load-resistance study (see :mod:`regenopt.studies.load_resistance`)."""

from regenopt.studies.load_resistance import main

raise SystemExit(main())
