from .util.blas import preset_single_thread

preset_single_thread()             # before numpy is imported (mbs.util.blas)

from .cli import main              # Ctrl-C while it loads: exit 130 (mbs.util.interrupt)

raise SystemExit(main())
