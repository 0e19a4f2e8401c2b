"""python -m studies.tradeoffs: the trade-off study (studies.tradeoffs.cli)."""
from studies.tradeoffs.cli import main

if __name__ == "__main__":
    main()
