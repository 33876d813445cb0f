"""`python -m usdlight` runs the command line."""

from usdlight.cli import main

raise SystemExit(main())
