from impulsekit.cli import main

raise SystemExit(main())
