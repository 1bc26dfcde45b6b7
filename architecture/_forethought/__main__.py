"""``python -m forethought``: the command line."""

from forethought.architecture.cli import main

raise SystemExit(main())
