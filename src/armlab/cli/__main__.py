"""``python -m armlab.cli``."""

from armlab.cli.app import main

if __name__ == "__main__":
    main()
