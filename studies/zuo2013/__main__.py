"""``python -m studies.zuo2013 --out DIR [--format png|svg|pdf] [--convention ...] [--points N]``."""

from regenopt.studies.zuo2013 import main

if __name__ == "__main__":
    raise SystemExit(main())
