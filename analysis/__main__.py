"""``python -m analysis --size {small,full} --out DIR``: execute the notebooks (see `runner`)."""

from analysis.runner import main

raise SystemExit(main())
