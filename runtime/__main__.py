"""``python -m impulsekit``: the command line."""

from impulsekit.cli import main

raise SystemExit(main())
