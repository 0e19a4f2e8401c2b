import sys

from .util.blas import preset_single_thread

preset_single_thread()             # before numpy is imported (mbs.util.blas)

try:
    from .cli import main
except KeyboardInterrupt:          # Ctrl-C while the libraries load
    print("interrupted", file=sys.stderr)
    raise SystemExit(130)

raise SystemExit(main())
