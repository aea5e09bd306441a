"""``python -m hhc``: the ``hhc`` command line."""

from hhc.cli import main

if __name__ == "__main__":
    main()
